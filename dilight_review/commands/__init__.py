"""The `dilight` subcommands, one module each; cli.py registers them."""

from __future__ import annotations

import click


def engine_ready(*, inbetweening: bool = False) -> None:
    """Before a command's first shot: on a machine where the engine's loops for what the
    command runs (correspondence; and inbetweening, when ``inbetweening``) are not compiled
    yet, say so on stderr and compile them (once per install)."""
    from dilight_review.engine.warmup import CORRESPONDENCE, INBETWEENING, prepare_compiled_loops

    stages = (CORRESPONDENCE, INBETWEENING) if inbetweening else (CORRESPONDENCE,)
    prepare_compiled_loops(lambda message: click.echo(f"dilight: {message}", err=True), stages)
