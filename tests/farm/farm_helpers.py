"""Running dilight in this process, for the farm tests."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner, Result

from dilight_review.cli import cli


def dilight(*arguments: str | Path) -> Result:
    """Run ``dilight ARGUMENTS`` in this process."""
    return CliRunner().invoke(cli, [str(argument) for argument in arguments],
                              catch_exceptions=False)
