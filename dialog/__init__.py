"""Command parsing, the dialogue manager and speech recognition (grows with the dialogue issue)."""
