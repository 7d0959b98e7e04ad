"""The refground command line and browser apps: wires `sim`, `grounding` and `dialog` together."""
