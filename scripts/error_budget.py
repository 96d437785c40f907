"""The error budget of the default plant: which cause makes how much of the tracking error.

Runs the lock-step experiment (``pc_host.run.LockstepRun``: ``spm sim``'s ``run_lockstep`` into a
``pc_host.runlog.RunLog``
in a temp folder; then ``pc_host.report.compute_report``) for the paper's trajectories in
a set of variants: the default plant with one cause switched off or changed alone, and the
nominal plant (``shared.config.nominal_plant``) with that cause alone. Causes: the payload's
10 % extra mass and its 10 mm offset, the damping and the reflected inertia departures,
Coulomb friction, the PC's model delay (2 ticks -> 1, the least the harness allows), the
estimator (the tracking observer's 80 Hz -> 200 Hz, the most the servo allows: plain
differencing is not a config choice), the plant's integrator (-> RK4 at 0.25 ms, the
reference).

Per variant over ``phases.track_1_12s`` (trajectory time 1..12 s, from the plant's truth):
pose error RMS x, y, z (um) and alpha, beta, gamma (mdeg), the least sliding inside-layer
fraction after the start transient (any leg), the peak force (any leg). The budget: a
cause's share is the RMS of the *difference* of the two runs' pose-error signals (tick by
tick) over the RMS of the base's, for the position (x, y, z together) and the angles; the
error is close to linear in the causes, and the last line says how close (the sum of the
default-plant contributions against default minus nominal).

    PYTHONPATH=$PWD .venv/bin/python scripts/error_budget.py [--quick] [--trajectory paper]
        [--only default,-friction,...] [--set key=value ...] [--json FILE]

``--quick``: 3 s of each trajectory (window 1..3 s): about half the time (the check, set-up,
approach and report cost the same).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_host.report import compute_report, recompute
from pc_host.run import LockstepRun
from pc_host.runlog import load_run
from pc_host.trajectory import load_trajectory
from shared.config import load_config, nominal_plant

WINDOW = "track_1_12s"
QUICK_DURATION_S = 3.0
ZERO6 = "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"

# cause -> (the --set items that switch it off on the default plant or change it on any
# plant, whether it is a departure of the plant from the nominal machine)
CAUSES = {
    "payload mass": (["plant.departures.payload_extra_fraction=0.0"], True),
    "payload offset": (["plant.departures.payload_offset_m=[0.0, 0.0]"], True),
    "damping": (["plant.departures.damping_factor=1.0"], True),
    "reflected inertia": (["plant.departures.reflected_inertia_factor=1.0"], True),
    "friction": ([f"plant.coulomb_friction_n={ZERO6}"], True),
    "delay 2->1": (["lockstep.model_delay_ticks=1"], False),
    "estimator 80->200 Hz": (["control.estimator_bandwidth_hz=200.0"], False),
    "integrator ->rk4 0.25ms": (["hal.sim.integrator=rk4", "hal.sim.timestep_s=0.00025"],
                                False),
}
# The integrators for the choice of [hal.sim]'s default, each against the finest (REFERENCE)
# on the same plant.
REFERENCE = "rk4 0.125ms"
INTEGRATORS = {
    "euler 0.5ms": ["hal.sim.integrator=euler", "hal.sim.timestep_s=0.0005"],
    "euler 0.25ms": ["hal.sim.integrator=euler", "hal.sim.timestep_s=0.00025"],
    "implicitfast 0.5ms": ["hal.sim.integrator=implicitfast", "hal.sim.timestep_s=0.0005"],
    "rk4 0.5ms": ["hal.sim.integrator=rk4", "hal.sim.timestep_s=0.0005"],
    "rk4 0.125ms": ["hal.sim.integrator=rk4", "hal.sim.timestep_s=0.000125"],
}


@dataclass(frozen=True)
class Variant:
    """One run: ``name``, the plant it starts from (``default`` / ``nominal``), the --set
    items."""

    name: str
    base: str
    overrides: tuple[str, ...]


def variants() -> list[Variant]:
    out = [Variant("default", "default", ()), Variant("nominal", "nominal", ())]
    for cause, (items, _) in CAUSES.items():
        out.append(Variant(f"default -{cause}", "default", tuple(items)))
    plant_causes = [c for c, (_, departs) in CAUSES.items() if departs]
    for cause, (items, departs) in CAUSES.items():
        if departs:     # the default plant with every other departure off
            others = [i for c in plant_causes if c != cause for i in CAUSES[c][0]]
            out.append(Variant(f"nominal +{cause}", "default", tuple(others)))
        else:
            out.append(Variant(f"nominal -{cause}", "nominal", tuple(items)))
    for base in ("default", "nominal"):
        for name, items in INTEGRATORS.items():
            out.append(Variant(f"{base} {name}", base, tuple(items)))
    return out


def config_of(variant: Variant, extra: list[str]):
    config = load_config(None, [*extra, *variant.overrides])
    return nominal_plant(config) if variant.base == "nominal" else config


def run_variant(variant: Variant, trajectory_name: str, extra: list[str],
                duration_s: float | None) -> dict:
    """One lock-step run of ``variant``: its figures over WINDOW and its pose-error signal."""
    config = config_of(variant, extra)
    trajectory = load_trajectory(trajectory_name)
    wall0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="spm-budget-") as tmp:
        folder = Path(tmp) / "run"
        # spm sim's own sequence: the check, run_lockstep into a RunLog, run.json
        result = LockstepRun(config, trajectory, folder, plant=variant.base,
                             duration_s=duration_s).run()
        run = load_run(folder)
        tel = np.array(run.telemetry)       # off the memory map before the folder goes
        off = recompute(run.config, tel)
        report = compute_report(run)
    window = report["phases"][WINDOW]
    first, last = window["tick_range"]
    sp_tick, fb_tick = tel["setpoint"]["tick"], tel["feedback"]["tick"]
    rows = (fb_tick >= first) & (fb_tick <= last) & (tel["truth_valid"] == 1)
    err = (tel["true_pose_m_rad"] - off.pose_cmd)[rows]
    after = report["sliding_inside_boundary_fraction_after_transient"]
    return {"variant": variant.name, "exit_code": result.exit_code, "outcome": result.outcome,
            "rms": window["pose_error_rms"]["true"],
            "inside_after_transient_min": min(f for f in after if f is not None),
            "inside_window_min": min(window["sliding_inside_boundary_fraction"]),
            "force_peak_n": max(window["force_peak_n"]),
            "wall_s": time.perf_counter() - wall0,
            "_ticks": sp_tick[rows], "_err": err}


def _norm_rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))


def contribution(a: dict, b: dict) -> tuple[np.ndarray, np.ndarray]:
    """a's pose-error signal minus b's over their common setpoint ticks, and a's there:
    (c, e), both (n, 6) m and rad."""
    _, ia, ib = np.intersect1d(a["_ticks"], b["_ticks"], return_indices=True)
    return a["_err"][ia] - b["_err"][ib], a["_err"][ia]


def _shares(c: np.ndarray, e: np.ndarray, e_ref: np.ndarray) -> dict:
    """RMS of the contribution c (um, mdeg), its share of e_ref's RMS, and its projection
    share <e, c> / <e, e> of e's mean square (these add up to 1 when the error is linear
    in the causes), position (x, y, z together) and angles."""
    out = {}
    for part, cols, scale in (("pos", slice(0, 3), 1e6), ("ang", slice(3, 6), np.degrees(1e3))):
        cc, ee = c[:, cols], e[:, cols]
        out[f"rms_{part}"] = _norm_rms(cc) * scale
        out[f"share_{part}"] = _norm_rms(cc) / _norm_rms(e_ref[:, cols])
        out[f"projection_{part}"] = float(np.sum(ee * cc) / np.sum(ee * ee))
    return out


def budget(results: dict[str, dict]) -> list[dict]:
    """Each cause's contribution to the default plant's error (default vs default -cause)
    and alone on the nominal plant (nominal +cause vs nominal), as _shares of the default
    plant's error."""
    base_d, base_n = results["default"], results["nominal"]
    out = []
    for cause in CAUSES:
        row = {"cause": cause}
        off = results.get(f"default -{cause}")
        if off is not None:
            c, e = contribution(base_d, off)
            row["in_default"] = _shares(c, e, base_d["_err"])
        alone = results.get(f"nominal +{cause}") or results.get(f"nominal -{cause}")
        if alone is not None:
            c, e = contribution(alone, base_n)
            if alone["variant"].startswith("nominal -"):
                c, e = -c, e - c        # the cause is what the nominal run has in addition
            row["alone"] = _shares(c, e, base_d["_err"])
        out.append(row)
    return out


def integrator_errors(results: dict[str, dict]) -> list[dict]:
    """Each integrator's error: the RMS of its pose-error signal minus the REFERENCE's on the
    same plant, position um and angles mdeg, and as a share of that plant's error RMS
    (``of_plant``) and of the default plant's (``of_default``)."""
    out = []
    for base in ("default", "nominal"):
        ref = results.get(f"{base} {REFERENCE}")
        if ref is None:
            continue
        for name in INTEGRATORS:
            r = results.get(f"{base} {name}")
            if r is not None and name != REFERENCE:
                c, e = contribution(r, ref)
                own = _shares(c, e, ref["_err"])
                of_default = _shares(c, e, results["default"]["_err"])
                out.append({"plant": base, "integrator": name, "um": own["rms_pos"],
                            "mdeg": own["rms_ang"], "of_plant": [own["share_pos"],
                                                                 own["share_ang"]],
                            "of_default": [of_default["share_pos"], of_default["share_ang"]]})
    return out


def print_integrators(rows: list[dict], file=sys.stdout) -> None:
    print(f"integrators against {REFERENCE} on the same plant (RMS of the difference of the "
          "pose-error signals; % of that plant's error, % of the default plant's)", file=file)
    for r in rows:
        print(f"  {r['plant']:8s} {r['integrator']:20s} {r['um']:7.2f} um {r['mdeg']:7.3f} mdeg"
              f"   of plant {r['of_plant'][0] * 100:5.1f}% {r['of_plant'][1] * 100:5.1f}%"
              f"   of default {r['of_default'][0] * 100:5.1f}% {r['of_default'][1] * 100:5.1f}%",
              file=file)


def linearity(results: dict[str, dict]) -> tuple[float, float] | None:
    """RMS of (default - nominal) minus the sum of the plant departures' contributions in
    the default plant, over RMS of (default - nominal), position and angles."""
    base_d, base_n = results["default"], results["nominal"]
    keys = [f"default -{c}" for c, (_, departs) in CAUSES.items() if departs]
    if not all(k in results for k in keys):
        return None
    common = base_d["_ticks"]
    for r in (base_n, *(results[k] for k in keys)):
        common = np.intersect1d(common, r["_ticks"])

    def at(r):
        return r["_err"][np.searchsorted(r["_ticks"], common)]
    total = at(base_d) - at(base_n)
    summed = sum(at(base_d) - at(results[k]) for k in keys)
    rest = total - summed
    return (_norm_rms(rest[:, :3]) / _norm_rms(total[:, :3]),
            _norm_rms(rest[:, 3:]) / _norm_rms(total[:, 3:]))


def print_table(trajectory: str, rows: list[dict], file=sys.stdout) -> None:
    print(f"\n{trajectory}: pose error RMS over {WINDOW} from the truth", file=file)
    print(f"{'variant':34s} {'x um':>7s} {'y um':>7s} {'z um':>7s} {'a mdeg':>7s} "
          f"{'b mdeg':>7s} {'g mdeg':>7s} {'in layer':>8s} {'peak N':>7s} {'wall s':>6s}",
          file=file)
    for r in rows:
        x, y, z, a, b, g = r["rms"]
        flag = "" if r["exit_code"] == 0 else f"  ({r['outcome']})"
        print(f"{r['variant']:34s} {x * 1e6:7.2f} {y * 1e6:7.2f} {z * 1e6:7.2f} "
              f"{np.degrees(a) * 1e3:7.3f} {np.degrees(b) * 1e3:7.3f} "
              f"{np.degrees(g) * 1e3:7.3f} {r['inside_after_transient_min'] * 100:7.2f}% "
              f"{r['force_peak_n']:7.0f} {r['wall_s']:6.1f}{flag}", file=file)


def print_budget(rows: list[dict], lin, file=sys.stdout) -> None:
    print("budget: each cause's contribution = RMS of the difference of two runs' pose-error "
          "signals, |x y z| um and |alpha beta gamma| mdeg; '% of default': of the default "
          "plant's error RMS; 'proj': <e, c> / <e, e>, its part of the mean square error",
          file=file)
    print(f"{'cause':24s} | {'in the default plant':^42s} | {'alone on the nominal plant':^42s}",
          file=file)
    head = f"{'um':>6s} {'mdeg':>6s} {'% of default':>13s} {'proj %':>13s}"
    print(f"{'':24s} | {head:42s} | {head:42s}", file=file)
    for r in rows:
        cells = []
        for key in ("in_default", "alone"):
            d = r.get(key)
            cells.append(f"{'-':>42s}" if d is None else (
                f"{d['rms_pos']:6.1f} {d['rms_ang']:6.2f} {d['share_pos'] * 100:6.1f} "
                f"{d['share_ang'] * 100:6.1f} {d['projection_pos'] * 100:6.1f} "
                f"{d['projection_ang'] * 100:6.1f}"))
        print(f"{r['cause']:24s} | {cells[0]:42s} | {cells[1]:42s}", file=file)
    if lin is not None:
        print(f"linearity: (default - nominal) minus the sum of the departures' contributions:"
              f" {lin[0] * 100:.1f}% (position), {lin[1] * 100:.1f}% (angles) of it", file=file)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_DURATION_S:g} s of each")
    ap.add_argument("--trajectory", action="append", choices=["paper", "paper-smooth"])
    ap.add_argument("--only", default="", help="comma-separated variant names (default and "
                    "nominal are always run)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="applied to every variant first")
    ap.add_argument("--json", type=Path, help="write the figures there")
    args = ap.parse_args(argv)
    wanted = {n.strip() for n in args.only.split(",") if n.strip()}
    chosen = [v for v in variants()
              if not wanted or v.name in wanted or v.name in ("default", "nominal")]
    duration = QUICK_DURATION_S if args.quick else None
    wall0 = time.perf_counter()
    report = {}
    for trajectory in args.trajectory or ["paper", "paper-smooth"]:
        results = {}
        for v in chosen:
            results[v.name] = run_variant(v, trajectory, args.set, duration)
            print(f"  {trajectory} {v.name}: {results[v.name]['wall_s']:.1f} s",
                  file=sys.stderr, flush=True)
        rows = budget(results)
        lin = linearity(results)
        print_table(trajectory, list(results.values()))
        print_budget(rows, lin)
        integrators = integrator_errors(results)
        print_integrators(integrators)
        report[trajectory] = {"integrators": integrators,
            "variants": [{k: v for k, v in r.items() if not k.startswith("_")}
                         for r in results.values()],
            "budget": rows, "linearity": lin}
    total = time.perf_counter() - wall0
    print(f"\n{sum(len(r['variants']) for r in report.values())} runs in {total:.0f} s "
          "of wall time")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
