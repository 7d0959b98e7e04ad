"""The benches behind `refground bench --suite ...`, one module per suite, and the browser
harness the app's bench and tests drive (`screenshot`: headless Chromium, the docs' images).

    refground bench --suite dialog --scenes 5      # app.bench.dialog.bench_dialog
    python -m app.bench.grounding                  # each module also runs on its own

grounding (latency per object count), proposals, scene, robot, dialog, speech, app. Each bench
prints its floors; the tests that hold a floor call the bench itself.
"""
