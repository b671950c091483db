"""Rerun dashboards of the chapter-6 scripts: robust posture (CRPC), wall pushing, peg-in-hole.

Built like :mod:`conductor.dashboard`: a view appears only for variables the
run records. Legends: :data:`POSTURE_STYLES` (``crpc_series`` logs them once).

- :func:`crpc_blueprint`: per-foot ``F_z`` and their difference (Eq. 6.15), the
  ankle moments, the ZMP and the ZMP difference of the feet (Eq. 6.11, 6.14),
  the upper-body orientation error (Eq. 6.13), the phase, and the posture
  targets the controllers command (``crpc.cmd.*``).
- :func:`push_blueprint`: the pushing force (wrist F/T) against its reference,
  the ZMP against the model's line (Eq. 6.6), a side view (x right, z up) of
  the hands' contact points, the CoM and the ZMP, and the posture targets.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun as rr
import rerun.blueprint as rrb

from conductor.dashboard import MEASURED, MEASURED_RIGHT, PLANNED, SIDE_PANELS, TRUTH, recorded_names, series_view
from conductor.dashboard import timing_views as loop_timing
from conductor.platform import Platform
from conductor.recording import entity_path
from conductor.script import ScriptContext

#: Legend name and color of the chapter-6 variables.
POSTURE_STYLES: dict[str, tuple[str, tuple[int, int, int]]] = {
    "ft.lfoot.fz": ("left F_z", MEASURED),
    "ft.rfoot.fz": ("right F_z", MEASURED_RIGHT),
    "crpc.df": ("F_l - F_r", PLANNED),
    "ft.lfoot.mx": ("left M_x", MEASURED),
    "ft.lfoot.my": ("left M_y", MEASURED),
    "ft.rfoot.mx": ("right M_x", MEASURED_RIGHT),
    "ft.rfoot.my": ("right M_y", MEASURED_RIGHT),
    "crpc.zmp.x": ("ZMP x (Eq. 6.11)", MEASURED),
    "crpc.zmp.y": ("ZMP y (Eq. 6.11)", MEASURED_RIGHT),
    "crpc.dzmp.x": ("ZMP difference x", MEASURED),
    "crpc.dzmp.y": ("ZMP difference y", MEASURED_RIGHT),
    "crpc.err.roll": ("roll error", MEASURED),
    "crpc.err.pitch": ("pitch error", MEASURED_RIGHT),
    "crpc.phase": ("phase", PLANNED),
    "push.force": ("push force (wrist F/T)", MEASURED),
    "push.force_ref": ("push force ref", PLANNED),
    "push.zmp_model": ("ZMP model (Eq. 6.6)", PLANNED),
    "push.zmp": ("ZMP measured", MEASURED),
    "truth.zmp.x": ("ZMP truth (sim)", TRUTH),
}

def crpc_series(ctx: ScriptContext) -> None:
    """Queue the legends of the recorded chapter-6 variables; call at the end of ``build``."""
    names = set(recorded_names(ctx))
    for name, (label, color) in POSTURE_STYLES.items():
        if name in names:
            ctx.static.append((entity_path(name), rr.SeriesLines(names=label, colors=color)))


def _views(*parts: rrb.View | rrb.Container | None) -> list:
    return [p for p in parts if p is not None]


def crpc_views(names: Sequence[str]) -> list:
    """The robust-posture views of :func:`crpc_blueprint`."""
    return _views(
        series_view("Foot F_z [N]", ["ft.lfoot.fz", "ft.rfoot.fz"], names),
        series_view("F_l - F_r [N] (Eq. 6.15)", ["crpc.df"], names),
        series_view("Ankle moments [N·m]", ["ft.lfoot.mx", "ft.lfoot.my", "ft.rfoot.mx", "ft.rfoot.my"], names),
        series_view("ZMP from the support center [m] (Eq. 6.11)", ["crpc.zmp.x", "crpc.zmp.y"], names),
        series_view("ZMP difference of the feet [m] (Eq. 6.14)", ["crpc.dzmp.x", "crpc.dzmp.y"], names),
        series_view("Upper-body orientation error [rad] (Eq. 6.13)", ["crpc.err.roll", "crpc.err.pitch"], names),
    )


def target_views(names: Sequence[str]) -> list:
    """The posture targets: CoM shift, pelvis orientation, leg lengths, sole tilts, and the phase."""
    return _views(
        series_view("CoM shift [m] (Eq. 6.16)", ["crpc.cmd.dx", "crpc.cmd.dy"], names),
        series_view("Pelvis orientation [rad] (Eq. 6.13)", ["crpc.cmd.roll", "crpc.cmd.pitch"], names),
        series_view("Leg lift [m] (Eq. 6.15)", ["crpc.cmd.lfoot.dz", "crpc.cmd.rfoot.dz"], names),
        series_view("Sole tilts [rad] (Eq. 6.14)", ["crpc.cmd.lfoot.pitch", "crpc.cmd.lfoot.roll",
                                                    "crpc.cmd.rfoot.pitch", "crpc.cmd.rfoot.roll"], names),
        series_view("CRPC phase", ["crpc.phase", "crpc.converged"], names),
    )


def _tabs(title: str, *tabs: tuple[str, list]) -> rrb.Blueprint:
    kept = [rrb.Grid(*views, grid_columns=2, name=name) for name, views in tabs if views]
    return rrb.Blueprint(rrb.Tabs(*kept, name=title), *SIDE_PANELS) if kept else rrb.Blueprint(*SIDE_PANELS)


def crpc_blueprint(platform: Platform, names: Sequence[str]) -> rrb.Blueprint:
    """Tabs: Robust posture (measurements), Posture targets, Timing."""
    timing = loop_timing(names)
    return _tabs(f"{platform.name} robust posture", ("Robust posture", crpc_views(names)),
                 ("Posture targets", target_views(names)), ("Timing", _views(timing)))


def push_views(names: Sequence[str]) -> list:
    """The pushing views of :func:`push_blueprint`."""
    return _views(
        series_view("Pushing force [N] (wrist F/T)", ["push.force", "push.force_ref"], names),
        series_view("ZMP x [m]: measured and Eq. 6.6", ["zmp.x", "push.zmp_model"], names),
        series_view("Force along each hand [N]", ["push.lhand.force", "push.rhand.force"], names),
        series_view("Wall force on the hands, world x [N]", ["push.lhand.fx", "push.rhand.fx"], names),
    )


def push_target_views(names: Sequence[str]) -> list:
    """The pushing posture targets: stance offsets, the posture hold, the hand targets and the phase."""
    return _views(
        series_view("Stance offsets [m, rad]", ["push.cmd.dx", "push.cmd.dz", "push.cmd.pitch"], names),
        series_view("Posture hold shift [m]", ["push.shift"], names),
        series_view("Fingertip targets x [m]", ["push.lhand.x", "push.rhand.x"], names),
        series_view("Phase", ["push.phase"], names),
    )


def push_blueprint(platform: Platform, names: Sequence[str]) -> rrb.Blueprint:
    """Tabs: Pushing (force, ZMP against Eq. 6.6), Posture targets, Timing."""
    return _tabs(f"{platform.name} pushing", ("Pushing", push_views(names)),
                 ("Posture targets", push_target_views(names)), ("Timing", _views(loop_timing(names))))


def peg_views(names: Sequence[str]) -> list:
    """The peg-in-hole views of :func:`peg_blueprint`."""
    return _views(
        series_view("Motion-capture error, hole target - peg tip [m]", ["peg.err.x", "peg.err.y", "peg.err.z"],
                    names),
        series_view("Peg tip: target (estimator frame) and truth (sim) z [m]", ["peg.target.z", "truth.peg.tip.z",
                                                                               "mocap.peg.z"], names),
        series_view("Peg tip x [m]", ["peg.target.x", "truth.peg.tip.x", "mocap.peg.x"], names),
        series_view("Stance feed-forward of the whole-body plan [m]", ["peg.cmd.dx", "peg.cmd.dy", "peg.cmd.dz"],
                    names),
        series_view("Phase", ["peg.phase", "crpc.phase"], names),
    )


def peg_blueprint(platform: Platform, names: Sequence[str]) -> rrb.Blueprint:
    """Tabs: Peg in hole, Robust posture (CRPC holding the stance), Posture targets, Timing."""
    return _tabs(f"{platform.name} peg in hole", ("Peg in hole", peg_views(names)),
                 ("Robust posture", crpc_views(names)), ("Posture targets", target_views(names)),
                 ("Timing", _views(loop_timing(names))))
