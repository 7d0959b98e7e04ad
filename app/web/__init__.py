"""The browser side (viser): the server, the scene nodes both views draw (point cloud, table,
camera frustum, arm), the simulation's pace, and `refground view` itself.

    config   ViewConfig, ViewError, check_port_free (no viser: the command line checks first)
    server   start_server, wait_for_interrupt
    scene    SceneNodes (cloud: world_cloud, arm: ArmView), pace: pace, Pacer
    view     SceneView, serve (`refground view`)

The robot app (`refground app`) is `app.ui`, built on these.
"""
