"""SVG import: cubic conversion, transforms, units and style (docs/format.md, "Curves",
"Canvas and units", "Style", "Regions")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scene_svg_helpers import drawing, evaluate

from dilight_review.errors import InputError
from dilight_review.scene.model import Curve

SAMPLES = np.linspace(0.0, 1.0, 11)


def only_curve(body: str, size: str = 'width="200" height="100"') -> Curve:
    curves = [curve for layer_key in drawing(body, size).layer_keys.values()
              for curve in layer_key.curves]
    assert len(curves) == 1
    return curves[0]


def on_ellipse_error(points: np.ndarray, centre, rx: float, ry: float, rotation: float) -> float:
    """Largest |r − 1| of points in the ellipse's normalised frame (0 on the ellipse)."""
    offset = points - np.asarray(centre)
    cos_r, sin_r = math.cos(rotation), math.sin(rotation)
    u = (offset[:, 0] * cos_r + offset[:, 1] * sin_r) / rx
    v = (-offset[:, 0] * sin_r + offset[:, 1] * cos_r) / ry
    return float(np.max(np.abs(np.hypot(u, v) - 1.0)))


def test_line_is_elevated_exactly():
    curve = only_curve('<path d="M 3 4 L 103 -46" stroke="#000"/>')
    assert curve.points.shape == (4, 2)
    expected = np.array([3.0, 4.0]) + SAMPLES[:, None] * np.array([100.0, -50.0])
    np.testing.assert_allclose(evaluate(curve.points, SAMPLES), expected, rtol=0, atol=1e-12)


def test_quadratic_is_elevated_exactly():
    p0, q, p2 = np.array([0.0, 0.0]), np.array([50.0, 80.0]), np.array([100.0, 10.0])
    curve = only_curve('<path d="M 0 0 Q 50 80 100 10" stroke="#000" fill="none"/>')
    t = SAMPLES[:, None]
    expected = (1 - t) ** 2 * p0 + 2 * (1 - t) * t * q + t**2 * p2
    np.testing.assert_allclose(evaluate(curve.points, SAMPLES), expected, rtol=0, atol=1e-12)


def test_smooth_and_relative_commands_resolve_to_absolute_cubics():
    curve = only_curve('<path d="m 10 10 h 10 v 10 c 0 5 5 5 5 0 s 5 -5 5 0 t 10 0"'
                       ' stroke="#000" fill="none"/>')
    assert curve.points.shape == (16, 2)
    np.testing.assert_array_equal(curve.points[:4], [[10, 10], [10 + 10 / 3, 10],
                                                     [10 + 20 / 3, 10], [20, 10]])
    np.testing.assert_array_equal(curve.points[6:13], [[20, 20], [20, 25], [25, 25], [25, 20],
                                                       [25, 15], [30, 15], [30, 20]])
    assert tuple(curve.points[-1]) == (40.0, 20.0)


def test_cubic_control_points_are_kept_as_written():
    curve = only_curve('<path d="M 1.5 2.25 C 3.125 4 5 6 7 8" stroke="#000" fill="none"/>')
    np.testing.assert_array_equal(curve.points, [[1.5, 2.25], [3.125, 4], [5, 6], [7, 8]])


def test_rotated_elliptical_arc_is_close_and_cut_at_90_degrees():
    rx, ry, rotation = 40.0, 20.0, math.radians(30)
    centre = np.array([100.0, 50.0])

    def point(angle: float) -> np.ndarray:
        x, y = rx * math.cos(angle), ry * math.sin(angle)
        return centre + np.array([x * math.cos(rotation) - y * math.sin(rotation),
                                  x * math.sin(rotation) + y * math.cos(rotation)])

    start, end = point(0.0), point(math.radians(200))
    x0, y0, x1, y1 = (float(value) for value in (*start, *end))
    curve = only_curve(f'<path d="M {x0!r} {y0!r} A 40 20 30 1 1 {x1!r} {y1!r}" stroke="#000"'
                       ' fill="none"/>')
    assert curve.segment_count == 3  # 200° in pieces of at most 90°
    np.testing.assert_array_equal(curve.points[0], start)
    np.testing.assert_array_equal(curve.points[-1], end)
    samples = evaluate(curve.points, np.linspace(0, 3, 301))
    assert on_ellipse_error(samples, centre, rx, ry, rotation) < 3e-4
    # the arc runs through angle 100° (sweep-flag 1 is increasing angle)
    assert np.min(np.linalg.norm(samples - point(math.radians(100)), axis=1)) < 0.05


def test_arc_with_zero_radius_is_a_line_and_arc_to_start_is_omitted():
    curve = only_curve('<path d="M 0 0 A 0 5 0 0 1 30 0 A 5 5 0 0 1 30 0" stroke="#000"'
                       ' fill="none"/>')
    np.testing.assert_allclose(curve.points, [[0, 0], [10, 0], [20, 0], [30, 0]])


def test_circle_ellipse_and_rounded_rect_are_quarter_arcs():
    key = drawing("""
      <circle id="c" cx="50" cy="40" r="30"/>
      <ellipse id="e" cx="10" cy="20" rx="8" ry="4"/>
      <rect id="r" x="10" y="10" width="40" height="20" rx="5"/>
      <rect id="s" x="1" y="2" width="3" height="4"/>""")
    curves = {curve.id: curve for curve in key.layer_keys["drawing"].curves}
    assert curves["c"].segment_count == 4 and curves["c"].closed
    assert on_ellipse_error(evaluate(curves["c"].points, np.linspace(0, 4, 401)),
                            (50, 40), 30, 30, 0) < 3e-4
    assert on_ellipse_error(evaluate(curves["e"].points, np.linspace(0, 4, 401)),
                            (10, 20), 8, 4, 0) < 3e-4
    assert curves["r"].segment_count == 8 and curves["r"].closed
    np.testing.assert_array_equal(curves["r"].points[0], [15, 10])
    np.testing.assert_array_equal(curves["r"].points[-1], [15, 10])
    np.testing.assert_array_equal(curves["s"].points[::3], [[1, 2], [4, 2], [4, 6], [1, 6],
                                                            [1, 2]])


def test_closing_segment_is_added_only_when_needed():
    open_end = only_curve('<path d="M 0 0 L 10 0 L 10 10 Z" stroke="#000"/>')
    assert open_end.closed and open_end.segment_count == 3
    np.testing.assert_array_equal(open_end.points[-1], open_end.points[0])
    already_there = only_curve('<path d="M 0 0 L 10 0 L 0 0 z" stroke="#000"/>')
    assert already_there.closed and already_there.segment_count == 2


def test_drawing_after_close_starts_at_the_subpath_start():
    key = drawing('<path id="p" d="M 5 5 L 10 5 Z L 5 10" stroke="#000" fill="none"/>')
    first, second = key.layer_keys["drawing"].curves
    assert (first.id, first.closed, second.id, second.closed) == ("p.0", True, "p.1", False)
    np.testing.assert_array_equal(second.points[[0, -1]], [[5, 5], [5, 10]])


def test_lone_move_is_dropped_and_zero_length_subpath_is_a_degenerate_segment():
    key = drawing('<path id="p" d="M 1 1 M 5 5 Z M 2 3 L 2 3 M 7 7" stroke="#000"'
                  ' fill="none"/>')
    dot, still = key.layer_keys["drawing"].curves
    np.testing.assert_array_equal(dot.points, [[5, 5]] * 4)
    assert dot.closed and dot.id == "p.0"
    np.testing.assert_array_equal(still.points, [[2, 3]] * 4)
    assert not still.closed and still.id == "p.1"


def test_path_data_is_read_up_to_an_error_and_must_start_with_moveto():
    curve = only_curve('<path d="M 0 0 L 10 10 L 20 oops 30" stroke="#000" fill="none"/>')
    assert curve.segment_count == 1
    key = drawing('<path d="L 10 10" stroke="#000"/>')
    assert key.layers == ()


def test_polyline_polygon_and_line():
    key = drawing("""
      <polyline id="pl" points="0,0 10,0 10,10 7" stroke="#000" fill="none"/>
      <polygon id="pg" points="0 0 10 0 10 10" stroke="#000" fill="none"/>
      <line id="ln" x1="1" y1="2" x2="3" y2="4" stroke="#000"/>""")
    curves = {curve.id: curve for curve in key.layer_keys["drawing"].curves}
    assert (curves["pl"].segment_count, curves["pl"].closed) == (2, False)
    assert (curves["pg"].segment_count, curves["pg"].closed) == (3, True)
    np.testing.assert_array_equal(curves["ln"].points[[0, -1]], [[1, 2], [3, 4]])


def test_ancestor_transforms_compose_in_svg_order():
    curve = only_curve("""
      <g transform="translate(100 50)"><g transform="rotate(90)">
        <path d="M 0 0 L 10 0" transform="scale(2 3)" stroke="#000"/></g></g>""")
    # scale first: (20, 0); then rotate 90°: (0, 20); then translate
    np.testing.assert_allclose(curve.points[[0, -1]], [[100, 50], [100, 70]], atol=1e-12)


def test_skew_is_applied_to_arc_geometry_exactly_as_an_affine_map():
    plain = only_curve('<circle cx="0" cy="0" r="10" stroke="#000" fill="none"/>')
    skewed = only_curve('<circle cx="0" cy="0" r="10" stroke="#000" fill="none"'
                        ' transform="skewX(30) scale(1 2)"/>')
    shear = math.tan(math.radians(30))
    expected = plain.points @ np.array([[1.0, 0.0], [0.0, 2.0]]) @ np.array([[1.0, 0.0],
                                                                             [shear, 1.0]])
    np.testing.assert_allclose(skewed.points, expected, atol=1e-12)


def test_units_without_viewbox_keep_user_units_and_size_canvas():
    key = drawing('<rect x="1in" y="0.5in" width="10mm" height="1pt" stroke="#000"/>',
                  'width="10mm" height="20mm"')
    assert (key.width, key.height) == pytest.approx((96 / 2.54, 2 * 96 / 2.54), rel=1e-15)
    (curve,) = key.layer_keys["drawing"].curves
    np.testing.assert_allclose(curve.points[0], [96.0, 48.0])
    np.testing.assert_allclose(curve.points[3], [96.0 + 96 / 2.54, 48.0])
    np.testing.assert_allclose(curve.points[6], [96.0 + 96 / 2.54, 48.0 + 4 / 3])


def test_viewbox_maps_user_units_onto_the_canvas():
    key = drawing('<path d="M 1 2 L 10 20" stroke="#000" stroke-width="0.5"/>',
                  'width="10mm" height="20mm" viewBox="0 0 10 20"')
    (curve,) = key.layer_keys["drawing"].curves
    scale = 96 / 25.4
    np.testing.assert_allclose(curve.points[[0, -1]], [[scale, 2 * scale],
                                                       [10 * scale, 20 * scale]])
    assert curve.stroke_width == pytest.approx(0.5 * scale)


def test_viewbox_offset_and_aspect_ratio_and_missing_size():
    key = drawing('<path d="M 10 10 L 20 10" stroke="#000"/>',
                  'viewBox="10 10 100 50" width="400"')
    assert (key.width, key.height) == (400.0, 200.0)
    (curve,) = key.layer_keys["drawing"].curves
    np.testing.assert_allclose(curve.points[[0, -1]], [[0, 0], [40, 0]])
    centred = drawing('<path d="M 0 0 L 10 0" stroke="#000"/>',
                      'viewBox="0 0 10 10" width="100" height="50"')
    (curve,) = centred.layer_keys["drawing"].curves
    np.testing.assert_allclose(curve.points[[0, -1]], [[25, 0], [75, 0]])
    assert drawing("", "").width == 100.0


def test_nested_svg_viewport_and_percentages():
    key = drawing("""<svg x="50" y="50" width="100" height="100">
        <circle cx="100%" cy="50%" r="10" stroke="#000" fill="none"/></svg>""",
                  'viewBox="0 0 200 200"')
    (curve,) = key.layer_keys["drawing"].curves
    np.testing.assert_allclose(curve.points[0], [160, 100])


def test_zero_or_negative_canvas_and_bad_viewbox_are_refused():
    with pytest.raises(InputError, match="canvas width must be positive"):
        drawing("", 'width="0" height="10"')
    with pytest.raises(InputError, match="viewBox width and height must be positive"):
        drawing("", 'viewBox="0 0 -5 10"')
    with pytest.raises(InputError, match=r'svg#s: viewBox="0 0 10" is not four numbers'):
        drawing("", 'id="s" viewBox="0 0 10"')


def test_stroke_colour_width_and_opacity():
    key = drawing("""
      <g opacity="0.5" transform="scale(2)">
        <g style="opacity: 50%">
          <path id="a" d="M0 0 L1 1" stroke="rgba(255, 0, 0, 0.5)" stroke-width="3"
                stroke-opacity="0.5" fill="none"/>
        </g>
        <path id="b" d="M0 0 L1 1" stroke="Navy" fill="none" transform="scale(4 1)"/>
        <path id="c" d="M0 0 L1 1" stroke="#abc" stroke-width="3" fill="none"
              vector-effect="non-scaling-stroke"/>
      </g>""")
    curves = {curve.id: curve for curve in key.layer_keys["layer 1"].curves}
    assert curves["a"].stroke == "#ff0000"
    assert curves["a"].opacity == pytest.approx(0.5 * 0.5 * 0.5 * 128 / 255)
    assert curves["a"].stroke_width == pytest.approx(6.0)
    assert (curves["b"].stroke, curves["b"].stroke_width) == ("#000080", pytest.approx(4.0))
    assert (curves["c"].stroke, curves["c"].stroke_width) == ("#aabbcc", 3.0)


def test_fill_only_elements_give_unstroked_contours_and_regions():
    key = drawing("""
      <path id="blob" d="M0 0 L 10 0 L 10 10 Z M 2 2 L 4 2 L 4 4 Z" fill="#00FF00"
            fill-rule="evenodd" fill-opacity="0.25" opacity="0.5"/>
      <path id="open" d="M0 0 L 10 0 L 10 10" fill="red" stroke="blue"/>
      <path id="none" d="M0 0 L 10 0" fill="none"/>
      <line id="ln" x2="10" fill="red"/>""")
    layer_key = key.layer_keys["drawing"]
    assert [(curve.id, curve.stroke) for curve in layer_key.curves] == [
        ("blob.0", None), ("blob.1", None), ("open", "#0000ff")]
    blob, open_region = layer_key.regions
    assert (blob.id, blob.contour, blob.fill, blob.fill_rule) == (
        "blob", ("blob.0", "blob.1"), "#00ff00", "evenodd")
    assert blob.opacity == pytest.approx(0.125)
    assert (open_region.id, open_region.contour, open_region.fill) == ("open", ("open",),
                                                                       "#ff0000")


def test_current_colour_and_paint_servers():
    key = drawing("""
      <defs>
        <linearGradient id="base"><stop offset="0" stop-color="#123456" stop-opacity="0.5"/>
        </linearGradient>
        <linearGradient id="linked" href="#base"/>
      </defs>
      <g color="#ff8800">
        <path id="a" d="M0 0 L1 1" stroke="currentColor" fill="none"/>
        <path id="b" d="M0 0 L1 1" stroke="url(#linked)" fill="none"/>
        <path id="c" d="M0 0 L1 1" stroke="url(#missing) #00ff00" fill="none"/>
        <path id="d" d="M0 0 L1 1" stroke="url(#missing)" fill="none"/>
      </g>""")
    curves = {curve.id: curve for curve in key.layer_keys["layer 1"].curves}
    assert curves["a"].stroke == "#ff8800"
    assert (curves["b"].stroke, curves["b"].opacity) == ("#123456", 0.5)
    assert curves["c"].stroke == "#00ff00"
    assert curves["d"].stroke == "#000000"


def test_unpainted_elements_are_skipped_except_as_guides():
    key = drawing("""
      <g id="ink">
        <path id="invisible" d="M0 0 L1 1" fill="none"/>
        <g id="guides"><path id="g" d="M0 0 L1 1" fill="none"/></g>
      </g>""")
    assert key.layer_keys["ink"].curves == ()
    assert [curve.id for curve in key.layer_keys["ink"].guides] == ["g"]


def test_use_applies_its_position_transform_and_inherited_style():
    key = drawing("""
      <defs><path id="stroke" d="M 0 0 L 10 0"/></defs>
      <use href="#stroke" x="5" y="7" transform="scale(2)" stroke="#ff0000" fill="none"/>""")
    (curve,) = key.layer_keys["drawing"].curves
    assert curve.stroke == "#ff0000"
    np.testing.assert_allclose(curve.points[[0, -1]], [[10, 14], [30, 14]])


def test_switch_draws_its_first_child_without_required_extensions():
    key = drawing("""
      <switch>
        <foreignObject requiredExtensions="http://ns.adobe.com/AdobeIllustrator/10.0/"/>
        <path id="chosen" d="M0 0 L1 1" stroke="#000"/>
        <path id="other" d="M0 0 L1 1" stroke="#000"/>
      </switch>""")
    assert [curve.id for curve in key.layer_keys["drawing"].curves] == ["chosen"]


def test_text_images_and_defs_content_are_not_read():
    key = drawing("""
      <defs><path id="template" d="M0 0 L1 1" stroke="#000"/></defs>
      <symbol id="sym"><path d="M0 0 L1 1" stroke="#000"/></symbol>
      <text x="1" y="1">hello</text>
      <image href="picture.png" width="10" height="10"/>""")
    assert key.layers == ()


@pytest.mark.parametrize(("attribute", "message"), [
    ('opacity="half"', r'path#p: opacity="half" is not a number'),
    ('stroke-width="thick"', r'path#p: stroke-width="thick" is not a length'),
    ('stroke-width="-1"', r"path#p: stroke-width is negative"),
    ('transform="rotate(45"', r"path#p: the transform has unbalanced parentheses"),
])
def test_unreadable_values_name_the_element_and_attribute(attribute, message):
    with pytest.raises(InputError, match=r"^test\.svg: " + message):
        drawing(f'<path id="p" d="M0 0 L1 1" stroke="#000" {attribute}/>')


def test_element_without_id_is_named_by_tag_and_position():
    with pytest.raises(InputError, match=r"^test\.svg: rect\[2\]: x=\"1furlong\""):
        drawing('<rect width="1" height="1"/><rect x="1furlong" width="1" height="1"/>')
