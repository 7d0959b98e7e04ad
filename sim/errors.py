"""The simulator's error type: bad input that the user can fix (unknown id, bad seed, ...)."""


class SimError(ValueError):
    """Raised with one sentence that says what was wrong and what is valid."""
