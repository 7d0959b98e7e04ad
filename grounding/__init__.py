"""Image + depth + text in, ranked objects out: proposals, two networks, training, evaluation."""


def __getattr__(name: str) -> object:  # lazily: importing grounding.errors must not load torch
    if name in ("Question", "describe"):
        from grounding import questions

        return getattr(questions, name)
    raise AttributeError(f"module 'grounding' has no attribute {name!r}")
