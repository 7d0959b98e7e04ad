"""The dialogue package's error type."""


class DialogError(ValueError):
    """Raised with one sentence that says what was wrong and what is valid."""
