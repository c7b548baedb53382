"""The loops the engine calls, with the argument types they are compiled ahead of time for.

Each entry is ``"module.function"`` of this package and its arguments in order, separated by
spaces: ``f8``, ``i8``, ``b1`` and ``c16`` are float64, int64, bool and complex128 scalars;
``f8[::1]``, ``f8[:,::1]`` and ``f8[:,:,::1]`` C-contiguous arrays of 1, 2 and 3 dimensions
(likewise for the other kinds); ``RoundSettings`` is :class:`.interface.RoundSettings`. The
engine passes exactly these types (``tests/engine/test_compiled_kernels.py`` runs the
samples and generated shots with nothing but the compiled copies); a call with other types
is served by numba's compilation of the same function instead (:mod:`.compiled`).

No import of numba here: the table is read when the package is built and at run time.
"""

from __future__ import annotations

ENTRY_POINTS: dict[str, str] = {
    "curves.distance_block": "c16[:,::1] c16[:,::1]",
    "curves.distance_matrix_mixed": (
        "f8[:,:,::1] f8[::1] i8[::1] i8[::1] f8[:,::1] c16[::1] c16[::1] f8[:,:,::1] f8[::1] "
        "i8[::1] i8[::1] f8[:,::1] i8 i8"),
    "curves.distance_pairs": "c16[:,::1] c16[:,::1]",
    "curves.distance_pairs_mixed": (
        "f8[:,:,::1] f8[::1] i8[::1] i8[::1] f8[:,::1] c16 c16 f8[:,:,::1] f8[::1] i8[::1] "
        "i8[::1] f8[:,::1] i8[::1] i8[::1] i8"),
    "curves.flatten_curves": "f8[:,::1] i8[::1]",
    "curves.mutual_nearest": "i8[::1] i8[::1] f8[::1] i8 i8",
    "curves.nearest_pairs": "f8[:,::1] f8[:,::1] i8 i8",
    "curves.paired_samples": (
        "f8[:,:,::1] f8[::1] i8[::1] i8[::1] f8[:,::1] c16 c16 f8[:,:,::1] f8[::1] i8[::1] "
        "i8[::1] f8[:,::1] c16 c16 i8[::1] i8[::1] i8[::1] b1[::1]"),
    "curves.sample_curves": "f8[:,:,::1] f8[::1] i8[::1] i8[::1] f8[:,::1] i8[::1] i8",
    "equalise.cut_curves": "f8[:,:,::1] i8[::1] i8[::1] f8[::1] i8[::1] f8[::1] i8[::1]",
    "equalise.gather_curves": "f8[:,::1] i8[::1] i8[::1] i8[::1]",
    "equalise.sample_layout": "f8[::1] i8[::1] i8[::1] f8",
    "equalise.sample_points": "f8[:,:,::1] i8[::1] f8[::1]",
    "equalise.scatter_finite_curves": "f8[:,::1] f8[:,::1] i8[::1] i8[::1] i8[::1]",
    "equalise.solve_pairs": "f8[:,::1] i8[::1] i8[::1] b1[::1] b1[::1] f8[::1] f8[::1]",
    "equalise.stacked_segments": "f8[:,::1] i8[::1]",
    "frames.blended_points": (
        "f8[:,::1] f8[:,::1] i8[::1] i8[::1] i8[::1] f8[:,::1] f8[:,::1] f8 f8[::1] i8[::1] "
        "f8[:,:,::1]"),
    "frames.intermediate_terms": "f8 f8 f8 f8 f8 f8 f8 f8 f8",
    "frames.placed_points": "f8[:,::1] i8[::1] f8[:,:,::1]",
    "frames.placements": "f8[:,::1] i8[::1] f8[::1]",
    "frames.shared_g1_joints": "f8[:,::1] f8[:,::1] i8[::1] b1[::1] f8 f8",
    "guides.search_guides": (
        "f8[:,::1] i8[::1] f8[:,::1] i8[::1] i8 b1 i8 f8 i8 i8 i8 i8 i8 i8 i8 f8 f8"),
    "matching.best_placements": "c16[:,::1] c16[:,::1] c16[::1] c16[::1] i8",
    "matching.confidences": "f8[::1] f8[::1] f8",
    "matching.match_allowed": "f8[:,::1] b1[:,::1]",
    "matching.nearest_rivals": "f8[:,::1] i8[::1] i8[::1]",
    "matching.similarity_of_samples": "c16[::1] c16[::1] f8 f8",
    "mffd.bounding_box": "f8[:,::1] f8[:,::1] f8[:,::1]",
    "mffd.displace": "f8[:,::1] f8 f8 f8 f8[:,:,::1] b1",
    "mffd.fit_levels": "f8[:,::1] f8[:,::1] f8 f8 f8 i8 i8 i8 f8 f8 f8[::1] f8 i8",
    "mffd.jacobian_determinants": "f8[:,::1] f8 f8 f8 f8[:,:,::1]",
    "mffd.refine": "f8[:,:,::1]",
    "mffd.refit_through_warp": "f8[:,::1] i8[::1] f8[:,::1] f8[:,::1] f8 i8 f8 f8 f8 f8[:,:,::1]",
    "warp.art_rounds": (
        "f8[:,::1] i8[::1] f8[:,::1] i8[::1] b1 b1 f8[::1] f8 f8 f8 f8 f8 RoundSettings"),
    "warp.guide_fit": (
        "f8[:,::1] i8[::1] f8[:,::1] i8[::1] i8[::1] i8[::1] b1[::1] f8[::1] f8 f8 f8 f8 "
        "RoundSettings i8 i8"),
    "warp.guide_rounds": (
        "f8[:,::1] i8[::1] f8[:,::1] i8[::1] i8[::1] i8[::1] b1[::1] f8[:,::1] i8[::1] "
        "f8[:,::1] i8[::1] b1 f8[::1] f8 f8 f8 f8 f8 RoundSettings i8 i8 f8[:,::1] "
        "f8[:,::1]"),
    "warp.median_cut": "f8[::1] f8 f8 f8",
    "warp.point_bounds": "f8[:,::1]",
}


def argument_types(entry: str) -> list[str]:
    """The argument type names of ``entry`` (a key of :data:`ENTRY_POINTS`), in order."""
    return ENTRY_POINTS[entry].split()


def kind_and_dimensions(name: str) -> tuple[str, int]:
    """An argument type name as its kind (``f8``, ``i8``, ``b1``, ``c16``, ``u1`` or
    ``RoundSettings``) and its dimensions (0 for a scalar or the settings)."""
    kind, _, dimensions = name.partition("[")
    return kind, dimensions.count(":") - dimensions.count("::")


def exported_name(entry: str) -> str:
    """The name of ``entry``'s function in the compiled extension: ``module__function``."""
    module, function = entry.split(".")
    return f"{module}__{function}"
