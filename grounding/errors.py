"""The grounding package's error type: bad input that the user can fix."""


class GroundingError(ValueError):
    """Raised with one sentence that says what was wrong and what is valid (names the file)."""
