"""One module per `refground` subcommand: `add_parser(subparsers)` and the function it runs."""
