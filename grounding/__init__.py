"""Image + depth + text in, ranked objects out: proposals, two networks, training, evaluation."""
