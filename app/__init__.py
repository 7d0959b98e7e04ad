"""The refground command line and browser apps: wires `sim`, `grounding` and `dialog` together.

Its public face:

    app.cli.main(argv)              # the `refground` console script (CONTRACT.md), exit status
    app.bridge.session(seed)        # World + Robot + robot adapter + DialogManager, one dialogue
    app.bridge.render_seed(seed)    # a seeded scene as a grounding Frame and its scene.json

Its rooms: `commands/` one module per subcommand, `bench/` the benchmarks (`python -m
app.bench.<suite>`), `web/` the scene viewer, `ui/` the interactive app, `bridge/` what joins the
packages (docs/architecture.md).
"""
