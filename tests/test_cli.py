"""The `dilight` command as a user runs it: info, init, convert, match and lighttable on the
bundled samples, and one-line errors with exit status 2 on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from dilight_review.cli import COMMANDS, cli
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene, write_scene_json
from dilight_review.scene.project import Fix, read_project, save_project
from dilight_review.workspace import sample_key_files

SAMPLES = Path(__file__).resolve().parents[1] / "dilight_review" / "samples"
ARM = sorted((SAMPLES / "limb-swing").glob("arm.*.svg"))


def run(*arguments: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(arguments), catch_exceptions=False)
    return result.exit_code, result.stdout, result.stderr


def test_info_json_reports_the_layer_tree_counts_and_pivots() -> None:
    code, out, _ = run("info", "--format", "json", *map(str, ARM))
    assert code == 0
    summary = json.loads(out)
    assert [key["frame"] for key in summary["keys"]] == [1, 13, 25]
    layers = {layer["path"]: layer for layer in summary["keys"][0]["layers"]}
    assert layers["upper_arm/forearm"]["parent"] == "upper_arm"
    assert layers["upper_arm/forearm"]["name"] == "forearm"
    assert layers["upper_arm"]["guides"] > 0 and layers["upper_arm"]["curves"] > 0
    assert all(layer["pivot"] is not None for layer in layers.values())


def test_init_then_match_json_has_the_pipeline_shape(tmp_path: Path) -> None:
    project = tmp_path / "arm.dilight.json"
    code, _, _ = run("init", *map(str, ARM), "-o", str(project))
    assert code == 0
    assert [key.frame for key in read_project(project).keys] == [1, 13, 25]
    code, out, _ = run("match", str(project), "--format", "json")
    assert code == 0
    document = json.loads(out)
    assert document["version"] == 1
    assert [(p["from_frame"], p["to_frame"]) for p in document["pairs"]] == [(1, 13), (13, 25)]
    layer = next(entry for entry in document["pairs"][0]["layers"]
                 if entry["layer"] == "upper_arm/forearm")
    assert set(layer) >= {"layer", "threshold", "similarity", "guides", "matches",
                          "unmatched_a", "unmatched_b", "regions"}
    assert set(layer["similarity"]) == {"scale", "angle_deg", "tx", "ty"}
    assert {"a", "b", "distance", "confidence", "reversed", "source"} <= set(layer["matches"][0])


def test_a_forced_fix_in_the_project_shows_as_fixed(tmp_path: Path) -> None:
    project_path = tmp_path / "arm.dilight.json"
    run("init", *map(str, ARM), "-o", str(project_path))
    code, out, _ = run("match", str(project_path), "--layer", "forearm", "--format", "json")
    layer = json.loads(out)["pairs"][0]["layers"][0]
    first, second = layer["matches"][0], layer["matches"][1]
    project = read_project(project_path).with_fix(
        Fix("upper_arm/forearm", 1, 13, "force", first["a"], second["b"]))
    save_project(project, project_path)
    code, out, _ = run("match", str(project_path), "--layer", "forearm", "--format", "json")
    assert code == 0
    matches = json.loads(out)["pairs"][0]["layers"][0]["matches"]
    forced = [m for m in matches if m["source"] == "forced"]
    assert [(m["a"], m["b"]) for m in forced] == [(first["a"], second["b"])]
    assert (first["a"], first["b"]) not in {(m["a"], m["b"]) for m in matches}


def test_match_table_is_readable_and_names_the_layers() -> None:
    code, out, _ = run("match", *map(str, ARM[:2]))
    assert code == 0
    assert "keys 1 -> 13" in out and "layer upper_arm/forearm" in out and "->" in out


def test_match_lists_the_legs_that_turn_about_their_hips_as_groups(tmp_path: Path) -> None:
    from tests.engine.articulated_figure import posed, scene_of

    figure = tmp_path / "figure.json"
    write_scene_json(scene_of(posed(0.0, 0.0), posed(35.0, -30.0)), figure)
    code, out, _ = run("match", str(figure), "--format", "json")
    assert code == 0
    layer = json.loads(out)["pairs"][0]["layers"][0]
    assert [group["members"] for group in layer["groups"]] == [
        [f"s{k}" for k in range(4, 8)], [f"s{k}" for k in range(8, 12)]]
    left = layer["groups"][0]
    assert set(left) == {"members", "partners", "similarity", "centre", "attached", "parent",
                         "cost", "layer_cost"}
    assert left["partners"] == left["members"] and left["attached"] and left["parent"] is None
    assert abs(left["similarity"]["angle_deg"] - 35.0) < 0.01
    assert abs(left["centre"][0] - 225.0) < 0.5 and abs(left["centre"][1] - 262.0) < 0.5
    assert left["cost"] < 0.5 * left["layer_cost"]
    code, out, _ = run("match", str(figure))
    assert code == 0
    assert "group 1 (4 strokes: s4, s5, s6, s7): scale 1.000 angle 35.0 about (225.0, 262.0)" \
        in out and "hangs from the layer" in out


def test_convert_gives_back_the_same_scene(tmp_path: Path) -> None:
    output = tmp_path / "arm.json"
    code, _, _ = run("convert", *map(str, ARM), "-o", str(output))
    assert code == 0
    assert load_scene([output]) == load_scene(ARM)


def test_lighttable_writes_key_i_warped_over_key_j(tmp_path: Path) -> None:
    output = tmp_path / "warped.svg"
    code, _, _ = run("lighttable", str(ARM[0]), str(ARM[1]), "-o", str(output))
    assert code == 0
    root = ElementTree.parse(output).getroot()
    paths = root.iter("{http://www.w3.org/2000/svg}path")
    sources = [(p.get("data-dilight-from"), p.get("data-dilight-to")) for p in paths]
    key_i_ids = {curve.id for curve in load_scene([ARM[0]]).keys[0].layer("upper_arm").curves}
    assert key_i_ids <= {source_a for source_a, _ in sources}
    assert any(source_b for _, source_b in sources)


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"", "empty"),
        (b"<svg xmlns='http://www.w3.org/2000/svg'><path id='p' d='M 0 0 L 1e400 1'/></svg>",
         "p"),
        (b"\x89PNG\r\n\x1a\n\x00\x00junk", "XML"),
    ],
)
def test_bad_input_is_one_line_and_exit_status_2(tmp_path: Path, content: bytes,
                                                  fragment: str) -> None:
    bad = tmp_path / "bad.0001.svg"
    bad.write_bytes(content)
    completed = subprocess.run([sys.executable, "-m", "dilight_review.cli", "info", str(bad)],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2
    assert "Traceback" not in completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0]
    assert fragment in lines[0].removeprefix(f"dilight: {bad}")


def test_a_missing_layer_name_lists_the_layers() -> None:
    code, _, err = run("match", *map(str, ARM[:2]), "--layer", "tail")
    assert code == 2
    assert "tail" in err and "upper_arm/forearm" in err


def test_help_lists_every_command_with_its_own_summary() -> None:
    """``dilight --help`` shows each subcommand's first docstring sentence without importing
    it; the summaries it shows are the commands' own."""
    code, out, _ = run("--help")
    assert code == 0
    listed = out.split("Commands:", 1)[1]
    context = click.Context(cli)
    for name, entry in COMMANDS.items():
        command = cli.get_command(context, name)
        assert command is not None and command.name == name
        assert command.get_short_help_str(limit=1000) == entry.summary
        assert name in listed
        assert " ".join(entry.summary.split()[:4]) in " ".join(listed.split())


def test_an_unknown_command_is_a_usage_error() -> None:
    code, _, err = run("matsh")
    assert code == 2
    assert "No such command 'matsh'" in err


def test_sample_lists_the_bundled_ones_when_the_name_is_wrong() -> None:
    with pytest.raises(InputError, match="bouncing-ball, head-turn, limb-swing"):
        sample_key_files("no-such-sample")
    assert [path.name for path in sample_key_files("limb-swing")] == [
        "arm.0001.svg", "arm.0013.svg", "arm.0025.svg"]
