"""`refground view`: the simulated scene in the browser (viser), to pick and place objects by id."""

from __future__ import annotations

import argparse

from app.web.config import ViewConfig, check_port_free


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    defaults = ViewConfig()
    parser = subparsers.add_parser(
        "view",
        help="show the scene, its point cloud and the arm in the browser",
        description="Serve the simulated scene in the browser: the camera's coloured point "
        "cloud, the arm moving as it picks and places objects chosen by id, and the camera.",
    )
    parser.add_argument("--seed", type=int, default=defaults.seed, help="scene seed (default 0)")
    parser.add_argument(
        "--objects", type=int, default=defaults.objects, help="objects in the scene, 1-30"
    )
    parser.add_argument(
        "--host", default=defaults.host, help="address to listen on (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=int, default=defaults.port, help="port to listen on (default 8080)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg = ViewConfig(seed=args.seed, objects=args.objects, host=args.host, port=args.port)
    check_port_free(cfg.host, cfg.port)
    from app.web.view import serve  # viser and the scene's meshes load once the settings are good

    serve(cfg)
    return 0
