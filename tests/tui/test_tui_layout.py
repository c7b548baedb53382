"""Readable names and room for the drawing: ids cut in the middle, a sidebar that can be
resized, a preview that can take the whole width."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from tui_helpers import press, review_screen, settle

from dilight_review.session import Session
from dilight_review.tui.app import make_app
from dilight_review.tui.screens.review import MIN_SIDEBAR_WIDTH, SIDEBAR_STEP
from dilight_review.tui.widgets.match_table import short_id


@given(st.text(min_size=0, max_size=60), st.integers(min_value=1, max_value=30))
def test_short_ids_keep_both_ends(curve_id: str, width: int) -> None:
    shown = short_id(curve_id, width)
    assert len(shown) <= width
    if len(curve_id) <= width:
        assert shown == curve_id
    else:
        head, _, tail = shown.partition("…")
        assert curve_id.startswith(head) and curve_id.endswith(tail)
        assert len(head) >= len(tail) >= len(head) - 1


def test_ids_that_share_a_start_stay_apart() -> None:
    ids = [f"eye_near-lash-{k}" for k in range(1, 9)]
    assert len({short_id(curve_id, 11) for curve_id in ids}) == len(ids)


async def test_sidebar_resizes_and_the_preview_maximises(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        sidebar = screen.query_one("#sidebar")
        start = sidebar.size.width
        preview_start = screen.preview.size.width
        await press(pilot, "less_than_sign")
        assert sidebar.size.width == start - SIDEBAR_STEP
        assert screen.preview.size.width == preview_start + SIDEBAR_STEP
        for _ in range(20):
            await press(pilot, "less_than_sign")
        assert sidebar.size.width == MIN_SIDEBAR_WIDTH
        await press(pilot, "greater_than_sign")
        assert sidebar.size.width == MIN_SIDEBAR_WIDTH + SIDEBAR_STEP
        await press(pilot, "p")
        assert not sidebar.display
        assert screen.preview.size.width > 70
        assert app.focused is screen.preview
        await press(pilot, "p")
        assert sidebar.display
