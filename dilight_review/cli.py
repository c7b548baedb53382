"""The ``dilight`` command. Thin: each subcommand opens the shot and calls the library."""

from __future__ import annotations

from typing import Any

import click

from dilight_review import __version__
from dilight_review.errors import InputError
from dilight_review.terminal_text import printable

#: Exit status for bad input (a file, an element or a field the user can fix).
EXIT_BAD_INPUT = 2
#: Exit status when the system refused something (a disk full, a permission denied).
EXIT_FAILED = 1


def _error_line(text: str) -> None:
    """``dilight: TEXT`` on stderr, on one line, with nothing from a file able to steer the
    terminal."""
    one_line = text.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")
    click.echo(f"dilight: {printable(one_line)}", err=True)


class DilightGroup(click.Group):
    """A click group that turns every ``InputError`` and every bad option into one line on
    stderr and status 2, and a refusal of the system (a full disk) into one line naming the
    file and status 1."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except InputError as error:
            _error_line(error.one_line())
            ctx.exit(EXIT_BAD_INPUT)
        except click.UsageError as error:
            option = f"{error.ctx.info_name}: " if error.ctx is not None else ""
            _error_line(f"{option}{error.format_message()}")
            ctx.exit(EXIT_BAD_INPUT)
        except MemoryError:
            _error_line("out of memory while reading the input")
            ctx.exit(EXIT_BAD_INPUT)
        except OSError as error:
            where = f"{error.filename}: " if error.filename else ""
            _error_line(f"{where}{error.strerror or error}")
            ctx.exit(EXIT_FAILED)


@click.group(cls=DilightGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="dilight")
def cli() -> None:
    """DiLight Review: find which stroke of one key frame becomes which stroke of the next,
    review the matches, and export the inbetweens."""


def _register() -> None:
    from dilight_review.commands.export import export_command
    from dilight_review.commands.match import lighttable_command, match_command
    from dilight_review.commands.review import review_command
    from dilight_review.commands.scene import convert_command, info_command, init_command

    for name, command in (("info", info_command), ("init", init_command),
                          ("convert", convert_command), ("match", match_command),
                          ("lighttable", lighttable_command), ("export", export_command),
                          ("review", review_command)):
        cli.add_command(command, name)


_register()


def main() -> None:
    """Entry point of the ``dilight`` console script."""
    cli(prog_name="dilight")


if __name__ == "__main__":
    main()
