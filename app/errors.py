"""The app's error type: bad input to a server or command that the user can fix."""


class AppError(ValueError):
    """Raised with one sentence that says what was wrong and what is valid."""
