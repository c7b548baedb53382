"""Names are data: ids, layer names and paths read from files reach the terminal without
escape sequences or control characters (``info``, ``match``, ``lighttable``, ``export``,
``convert``, ``init`` and every error line), and JSON output keeps them exact, lone
surrogates included (written as ``\\uXXXX`` escapes)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from dilight_review.cli import cli
from dilight_review.scene.io import load_scene, write_scene_json

REPO = Path(__file__).resolve().parents[2]
SAMPLE = sorted((REPO / "dilight_review" / "samples" / "limb-swing").glob("arm.*.svg"))

#: A curve id that retitles a terminal, moves its cursor, rings its bell and is Rich markup,
#: with a C1 CSI and a lone surrogate.
HOSTILE = "\x1b]0;pwned\x07[/]\x1b[2J\x9b31m\ud800\x07[bold]x"
#: What may not reach a terminal: C0 (but newline), DEL, C1, surrogates.
UNSAFE = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\ud800-\udfff]")


def run(*arguments: str) -> Result:
    return CliRunner().invoke(cli, list(arguments), catch_exceptions=True)


@pytest.fixture
def hostile_scene(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``shot.json``: the sample's keys with one curve, one layer name and each key's
    source renamed to hostile text."""
    monkeypatch.chdir(tmp_path)
    for key in SAMPLE:
        shutil.copy2(key, tmp_path / key.name)
    write_scene_json(load_scene([tmp_path / key.name for key in SAMPLE]),
                     tmp_path / "plain.json")
    document = json.loads((tmp_path / "plain.json").read_text(encoding="utf-8"))
    for key in document["keys"]:
        key["source"] = f"{HOSTILE}.svg"
        for layer in key["layers"]:
            for curve in layer["curves"]:
                if curve["id"] == "skin":
                    curve["id"] = HOSTILE
            for region in layer["regions"]:
                region["contour"] = [HOSTILE if name == "skin" else name
                                     for name in region["contour"]]
    (tmp_path / "shot.json").write_text(json.dumps(document), encoding="utf-8")
    return tmp_path / "shot.json"


def assert_printable(result: Result) -> None:
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        repr(result.exception)
    assert not UNSAFE.search(result.output), repr(result.output[:2000])


def test_info_and_match_print_names_without_control_characters(hostile_scene: Path) -> None:
    for arguments in (["info", "shot.json"], ["match", "shot.json"],
                      ["match", "shot.json", "--layer", "upper_arm"]):
        result = run(*arguments)
        assert result.exit_code == 0, result.output
        assert_printable(result)
    table = run("match", "shot.json").output
    assert "[/]" in table and "pwned" not in table  # markup shown as written, OSC removed


def test_json_output_keeps_names_exact(hostile_scene: Path) -> None:
    document = json.loads(run("match", "--format", "json", "shot.json").output)
    ids = {match["a"] for pair in document["pairs"] for layer in pair["layers"]
           for match in layer["matches"]}
    assert HOSTILE in ids
    summary = json.loads(run("info", "--format", "json", "shot.json").output)
    assert summary["keys"][0]["file"] == f"{HOSTILE}.svg"


def test_a_scene_with_lone_surrogates_converts_and_reads_back_exactly(
        hostile_scene: Path) -> None:
    result = run("convert", "shot.json", "-o", "again.json")
    assert result.exit_code == 0, result.output
    assert_printable(result)
    text = (hostile_scene.parent / "again.json").read_bytes().decode("utf-8")
    assert "\\ud800" in text
    again = load_scene([hostile_scene.parent / "again.json"])
    ids = {curve.id for key in again.keys for layer in key.layers.values()
           for curve in layer.curves}
    assert HOSTILE in ids


def test_writers_of_other_formats_replace_lone_surrogates(hostile_scene: Path) -> None:
    """SVG cannot hold a lone surrogate: the light table writes U+FFFD in its place."""
    result = run("lighttable", "shot.json", "--pair", "1", "-o", "light.svg")
    assert result.exit_code == 0, result.output
    assert_printable(result)
    text = (hostile_scene.parent / "light.svg").read_bytes().decode("utf-8")
    assert "\ud800" not in text


def test_errors_and_warnings_naming_hostile_text_are_one_printable_line(
        hostile_scene: Path) -> None:
    document = json.loads(hostile_scene.read_text(encoding="utf-8"))
    document["keys"][0]["layers"][0]["path"] = HOSTILE
    hostile_scene.write_text(json.dumps(document), encoding="utf-8")
    for arguments in (["info", "shot.json"], ["match", "shot.json"],
                      ["export", "shot.json", "--svg", "o/f.####.svg"],
                      ["convert", "shot.json", "-o", "x.json"],
                      ["init", "shot.json", "-o", "x.dilight.json"],
                      ["lighttable", "shot.json", "-o", "x.svg", "--pair", "1"],
                      ["match", "shot.json", "--layer", HOSTILE]):
        result = run(*arguments)
        assert result.exit_code == 2, (arguments, result.output)
        assert_printable(result)
        assert len(result.output.strip().splitlines()) == 1, result.output


def test_an_svg_layer_name_with_controls_is_shown_safely(tmp_path: Path) -> None:
    """XML cannot hold C0 controls, but C1 ones (U+009B CSI, U+009D OSC) it can."""
    svg = tmp_path / "k.0001.svg"
    svg.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape='
        '"http://www.inkscape.org/namespaces/inkscape" width="100" height="100">'
        '<g inkscape:groupmode="layer" inkscape:label="&#x9d;0;pwned&#x9c;[red]arm">'
        '<path id="a&#x9b;2J" d="M0 0 L10 10" stroke="#000"/></g></svg>', encoding="utf-8")
    for arguments in (["info", str(svg)], ["match", str(svg)]):
        result = run(*arguments)
        assert result.exit_code == 0, result.output
        assert_printable(result)
