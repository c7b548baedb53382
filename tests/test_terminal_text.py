"""Names from files never reach a terminal as control sequences or markup."""

from hypothesis import given
from hypothesis import strategies as st
from rich.text import Text

from dilight_review.terminal_text import markup_safe, printable


def test_osc_title_sequence_is_removed() -> None:
    assert printable("arm\x1b]0;pwned\x07-L") == "arm-L"


def test_csi_sequence_is_removed() -> None:
    assert printable("\x1b[2J\x1b[31mred") == "red"


def test_c1_and_c0_controls_become_question_marks() -> None:
    assert printable("a\x00b\x85c\x7f") == "a?b?c?"


def test_lone_surrogate_is_replaced() -> None:
    assert printable("id\ud800") == "id?"


def test_markup_is_shown_as_written() -> None:
    assert Text.from_markup(markup_safe("[/]")).plain == "[/]"
    assert Text.from_markup(markup_safe("[bold]x[/bold]")).plain == "[bold]x[/bold]"
    for name in ("\\[", "a\\[b", "\\[x]", "\\\\[x]", "end\\", "[a[b]"):
        assert Text.from_markup(f"[bold]{markup_safe(name)}[/bold]").plain == name


@given(st.text())
def test_nothing_printable_contains_a_control(text: str) -> None:
    shown = printable(text)
    assert not any(ord(c) < 0x20 or 0x7F <= ord(c) <= 0x9F for c in shown)
    shown.encode("utf-8")
    assert Text.from_markup(f"[bold]{markup_safe(text)}[/bold]").plain == shown
