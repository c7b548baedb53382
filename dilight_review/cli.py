"""The ``dilight`` command. Thin: each subcommand opens the shot and calls the library."""

from __future__ import annotations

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
    from dilight_review.commands.export import export_command
    from dilight_review.commands.farm import farm_job_command, freeze_command
    from dilight_review.commands.match import lighttable_command, match_command
    from dilight_review.commands.review import review_command
    from dilight_review.commands.scene import convert_command, info_command, init_command

    for name, command in (("info", info_command), ("init", init_command),
                          ("convert", convert_command), ("match", match_command),
                          ("lighttable", lighttable_command), ("export", export_command),
                          ("review", review_command), ("freeze", freeze_command),
                          ("farm-job", farm_job_command)):
        cli.add_command(command, name)


_register()


def main() -> None:
    """Entry point of the ``dilight`` console script."""
    cli(prog_name="dilight")


if __name__ == "__main__":
    main()
