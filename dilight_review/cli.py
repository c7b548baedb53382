"""The ``dilight`` command. Thin: each subcommand opens the shot and calls the library."""

from __future__ import annotations

import sys
from typing import Any

import click

from dilight_review import __version__
from dilight_review.errors import InputError

#: Exit status for bad input (a file, an element or a field the user can fix).
EXIT_BAD_INPUT = 2
#: Exit status when the system refused something (a disk full, a permission denied).
EXIT_FAILED = 1


class DilightGroup(click.Group):
    """A click group that turns every ``InputError`` into one line on stderr and status 2."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except InputError as error:
            click.echo(f"dilight: {error.one_line()}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except MemoryError:
            click.echo("dilight: out of memory while reading the input", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except OSError as error:
            where = f"{error.filename}: " if error.filename else ""
            click.echo(f"dilight: {where}{error.strerror or error}", err=True)
            ctx.exit(EXIT_FAILED)


@click.group(cls=DilightGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="dilight")
def cli() -> None:
    """DiLight Review: find which stroke of one key frame becomes which stroke of the next,
    review the matches, and export the inbetweens."""


def _register() -> None:
    from dilight_review.commands.scene import convert_command, info_command, init_command

    cli.add_command(info_command, "info")
    cli.add_command(init_command, "init")
    cli.add_command(convert_command, "convert")
    for module_name, command_name, attribute in (
        ("dilight_review.commands.match", "match", "match_command"),
        ("dilight_review.commands.match", "lighttable", "lighttable_command"),
        ("dilight_review.commands.export", "export", "export_command"),
        ("dilight_review.commands.review", "review", "review_command"),
    ):
        try:
            module = __import__(module_name, fromlist=[attribute])
        except ModuleNotFoundError as error:
            if error.name and error.name.startswith("dilight_review"):
                continue
            raise
        cli.add_command(getattr(module, attribute), command_name)


_register()


def main() -> None:
    """Entry point of the ``dilight`` console script."""
    cli(prog_name="dilight")


if __name__ == "__main__":
    main()
    sys.exit(0)
