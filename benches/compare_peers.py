#!/usr/bin/env python3
"""planecal against its peers, in one run on one machine: a UR5 (example-robot-data's joint origins).

    python benches/compare_peers.py                       # everything installed
    python benches/compare_peers.py --sizes 120 --skip figaroh
    python benches/compare_peers.py --json out.json       # also write the figures as JSON
    python benches/compare_peers.py --skip jacobian scipy --figaroh-sizes 1000 --joint-noise 0   # exact readings
    python benches/compare_peers.py --figaroh-10k          # add the FIGAROH row at 10⁴ points (≈ 90 s more)
    python benches/compare_peers.py --anchor ur5=ur5.log panda=panda.log   # + Pinocchio C++ figures

Set-up (one venv)::

    python -m venv /tmp/bench-venv
    /tmp/bench-venv/bin/pip install ./crates/planecal-py pin example-robot-data scipy figaroh
    /tmp/bench-venv/bin/python benches/compare_peers.py

Sections (a peer that is not installed is skipped with a message saying what to install):

1. **Per-touch Jacobian.** planecal's analytic ``Model.point_jacobian`` (3 × 60: every
   parameter of the UR5 model, batched over N configurations in Rust, and one call from Python)
   against Pinocchio's ``forwardKinematics`` + ``updateFramePlacement`` +
   ``computeFrameKinematicRegressor`` (the analytic 6 × 36 identification Jacobian of a frame
   with respect to the six joint placements), one configuration per Python call. The forward
   kinematics of both are first checked against each other at a probe frame.
2. **scipy ``least_squares`` on the same plane problem** (UR5, 4 known planes, the unknowns
   planecal's observability analysis selects): method ``lm`` with the Jacobian from planecal
   (``point_jacobian(free_only=True)`` projected on the plane normals), and with scipy's
   finite differences (``jac="2-point"``). Both against ``planecal.calibrate`` on the same data.
3. **FIGAROH geometric calibration** of the UR5 from point measurements (positions of a probe on
   ``ee_link``, the probe offset estimated), at each ``--figaroh-sizes`` count, against
   ``planecal.calibrate`` on the same readings. FIGAROH is driven through its own API: a unified
   YAML config and a CSV file written to a temporary folder, ``BaseCalibration(robot, cfg)``,
   ``initialize()``, ``solve()``. FIGAROH 1.0.2's unified-config conversion never sets
   ``known_baseframe``/``known_tipframe``, which ``create_param_list`` reads (a ``KeyError``
   otherwise); the script sets them (base known: the points are measured in the base frame;
   tip unknown: the probe offset is estimated) and says so.

Data: an "actual" UR5 = nominal with the 42 joint-frame parameters moved by up to 1 mm / 0.1°
(``planecal.perturb``, seed 5); joint readings get uniform noise of σ = 50 µrad. Touches are put
on the planes by Newton steps on ``nᵀr(q) + d = 0`` from random joints (batched through planecal's
``fk``/``joint_jacobian``); point targets are the actual robot's exact tool points. Accuracy is
the tool-point error of each calibrated model against the actual robot on 2000 held-out random
configurations (mean / max, mm).

4. **The ratios of issue 19's table**, from the figures above and, for the per-touch rows, the
   Rust kernel timed in the same run (``target/release/examples/touch_kernel``, built by
   ``cargo build --release -p planecal-core --example touch_kernel``; one core, no Python) and
   a Pinocchio C++ benchmark's output (``--anchor ARM=FILE``: lines ``fk+regressor X ns, fk Y ns,
   frame jacobian Z ns``, the median over them is taken): plane row against FK + frame
   regressor, point Jacobian against the frame Jacobian, the batched Python ``point_jacobian``
   against the Rust kernel, ``planecal.calibrate`` against scipy with planecal's Jacobian, and
   against FIGAROH.

Timing: median wall time of ``--repeats`` runs after a warm-up of at least 0.2 s of calls, at least
one (``WARMUP_S``; FIGAROH: fewer at large sizes,
see ``--figaroh-repeats``). planecal runs its batched work on all cores (rayon); FIGAROH and the
Pinocchio loop are single-threaded Python. The load average is printed at start and end: other
jobs on the machine slow every figure.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import glob
import io
import json
import logging
import os
import pathlib
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import types
import warnings

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]

# Joint origins of example-robot-data's ur_description/urdf/ur5_robot.urdf (the same numbers as
# benches/peers_common.rs), chain base_link → ee_link.
UR5_URDF = """<?xml version="1.0"?>
<robot name="ur5">
  <link name="base_link"/><link name="shoulder_link"/><link name="upper_arm_link"/><link name="forearm_link"/>
  <link name="wrist_1_link"/><link name="wrist_2_link"/><link name="wrist_3_link"/><link name="ee_link"/>
  <joint name="shoulder_pan_joint" type="revolute"><parent link="base_link"/><child link="shoulder_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.089159"/><axis xyz="0 0 1"/>
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15"/></joint>
  <joint name="shoulder_lift_joint" type="revolute"><parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.13585 0.0"/><axis xyz="0 1 0"/>
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15"/></joint>
  <joint name="elbow_joint" type="revolute"><parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1197 0.425"/><axis xyz="0 1 0"/>
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15"/></joint>
  <joint name="wrist_1_joint" type="revolute"><parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225"/><axis xyz="0 1 0"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/></joint>
  <joint name="wrist_2_joint" type="revolute"><parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0"/><axis xyz="0 0 1"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/></joint>
  <joint name="wrist_3_joint" type="revolute"><parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465"/><axis xyz="0 1 0"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/></joint>
  <joint name="ee_fixed_joint" type="fixed"><parent link="wrist_3_link"/><child link="ee_link"/>
    <origin rpy="0.0 0.0 1.57079632679" xyz="0.0 0.0823 0.0"/></joint>
</robot>
"""
UR5_TOOL = np.array([0.1, 0.0, 0.05])  # probe in ee_link: 10 cm along the flange normal, 5 cm off axis
UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
FREE = ["shoulder_*", "elbow_*", "wrist_*"]  # the 42 joint-frame parameters
NOISE = 50e-6  # joint reading noise, uniform with σ = 50 µrad
PLANES = [  # (normal, a point on the plane) — four planes with no common point
    ((0.0, 0.0, 1.0), (0.0, 0.0, 0.15)),
    ((1.0, 0.0, 0.0), (0.45, 0.0, 0.0)),
    ((0.0, 1.0, 0.0), (0.0, 0.45, 0.0)),
    ((1.0, 1.0, 1.0), (0.35, 0.35, 0.45)),
]
N_VALIDATION = 2000


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def load(name: str, install: str):
    try:
        return __import__(name)
    except Exception as e:  # ImportError, or a broken native module
        print(f"  [skip] `{name}` is not importable ({type(e).__name__}: {e}); install it with `pip install {install}`")
        return None


# Calls after which the batched Jacobian reuses freed memory (see section 1).
STEADY_REPEATS = 15


# Warm-up before a timed series: calls for at least this long (at least one). Right after the
# set-up's burst of work a VM can run the first calls slower than the steady ones
# (docs/benchmarks.md): one warm-up call would measure that transient instead of the steady
# figure. Every contender gets the same warm-up.
WARMUP_S = 0.2


def timed(f, repeats: int, warmup: bool = True):
    """(median seconds, last result) of `repeats` calls after warming up (`WARMUP_S`)."""
    out = None
    if warmup:
        start = time.perf_counter()
        out = f()
        while time.perf_counter() - start < WARMUP_S:
            out = f()
    ts = []
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def fmt_t(s: float) -> str:
    if s < 1e-6:
        return f"{s * 1e9:.0f} ns"
    if s < 1e-3:
        return f"{s * 1e6:.2f} µs"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def load_avg() -> str:
    try:
        a = os.getloadavg()
        return f"load average {a[0]:.2f} {a[1]:.2f} {a[2]:.2f} on {os.cpu_count()} cores"
    except OSError:
        return "load average unknown"


def erd_ur5_urdf():
    """Path of example-robot-data's ur5_robot.urdf, or None."""
    pats = [os.path.join(p, "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf") for p in sys.path]
    pats.append(os.path.join(sys.prefix, "lib/python3*/site-packages/cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    for p in pats:
        hits = glob.glob(p)
        if hits:
            return hits[0]
    return None


def random_q(rng, n):
    return rng.uniform(-np.pi, np.pi, (n, 6))


def noisy(rng, q):
    return q + rng.uniform(-1.0, 1.0, q.shape) * np.sqrt(3.0) * NOISE  # drawn even when NOISE = 0


def point_errors(pred, truth):
    e = np.linalg.norm(pred - truth, axis=1)
    return float(e.mean()), float(e.max())


def mm(pair):
    return f"{pair[0] * 1e3:.4f} / {pair[1] * 1e3:.4f}"


# ----------------------------------------------------------------------------------------------
# planecal side
# ----------------------------------------------------------------------------------------------


def planecal_models(pc, tmp):
    path = pathlib.Path(tmp) / "ur5.urdf"
    path.write_text(UR5_URDF)
    nominal = pc.Model.from_urdf(str(path), "base_link", "ee_link", tool_point=UR5_TOOL)
    nominal.set_free_only(FREE)
    actual = pc.perturb(nominal, 1e-3, np.radians(0.1), seed=5)
    return nominal, actual


def planes(pc):
    out = []
    for n, x in PLANES:
        n = np.asarray(n) / np.linalg.norm(n)
        out.append(pc.Plane(n, -float(n @ np.asarray(x))))
    return out


def touches_on_planes(actual, pls, n, rng):
    """n touches round-robin over the planes: batched Newton projection of random joints."""
    idx = np.arange(n) % len(pls)
    normals = np.array([p.normal for p in pls])[idx]
    offsets = np.array([p.offset for p in pls])[idx]
    q = random_q(rng, n)
    done = np.zeros(n, bool)
    for _ in range(40):
        todo = ~done
        if not todo.any():
            break
        f = np.einsum("ij,ij->i", normals[todo], actual.fk(q[todo])) + offsets[todo]
        ok = np.abs(f) < 1e-13
        sub = np.flatnonzero(todo)
        done[sub[ok]] = True
        sub, f = sub[~ok], f[~ok]
        if len(sub) == 0:
            break
        jj = actual.joint_jacobian(q[sub])[:, :3, :]
        g = np.einsum("ij,ijk->ik", normals[sub], jj)
        gg = (g * g).sum(1)
        bad = gg < 1e-6
        step = np.clip(f / np.where(bad, 1.0, gg), -2.0, 2.0)
        q[sub] -= step[:, None] * g
        q[sub[bad]] = random_q(rng, int(bad.sum()))  # restart the degenerate ones
    # redo the few that did not converge or left the limits
    lim = actual.joint_limits
    bad = ~done | ~np.all((q >= lim[:, 0]) & (q <= lim[:, 1]), axis=1)
    if bad.any():
        q2, i2 = touches_on_planes(actual, pls, int(bad.sum()) * len(pls), rng)
        # keep the plane assignment: take replacements made for the same plane
        for k in np.flatnonzero(bad):
            j = np.flatnonzero(i2 == idx[k])[0]
            q[k] = q2[j]
            i2[j] = -1
    return q, idx


# ----------------------------------------------------------------------------------------------
# 1. per-touch Jacobian
# ----------------------------------------------------------------------------------------------


def section_jacobian(pc, pin, args, results, tmp):
    print("\n== 1. Per-touch Jacobian (UR5) ==")
    rng = np.random.default_rng(1)
    Q = random_q(rng, args.jac_n)
    if pc is None:
        print("  [skip] planecal is not importable (`pip install ./crates/planecal-py`)")
    else:
        nominal, _ = planecal_models(pc, tmp)
        # The first calls of a process each get fresh pages for the 14 MB result (glibc maps a
        # large block anew until its adaptive mmap threshold has grown past it) and pay their
        # page faults; a loop of calls soon reuses freed memory. Both regimes are printed; the
        # ratio table uses the steady one, what a calibration loop sees.
        t_cold, _ = timed(lambda: nominal.point_jacobian(Q), args.repeats, warmup=False)
        t, J = timed(lambda: nominal.point_jacobian(Q), max(args.repeats, STEADY_REPEATS))
        t1, _ = timed(lambda: nominal.point_jacobian(Q[0]), 2000 if args.repeats > 1 else 1)
        tf, _ = timed(lambda: nominal.fk(Q), args.repeats)
        print(f"  planecal point_jacobian, batched over {len(Q)} configurations ({J.shape[1]}×{J.shape[2]}, all cores): {fmt_t(t / len(Q))} per touch (steady), {fmt_t(t_cold / len(Q))} in the first {args.repeats} calls of the process (fresh pages)")
        print(f"  planecal point_jacobian, one configuration per Python call: {fmt_t(t1)} per touch (binding overhead included)")
        print(f"  planecal fk, batched: {fmt_t(tf / len(Q))} per configuration")
        results["planecal_jacobian_batched_s"] = t / len(Q)
        results["planecal_jacobian_batched_cold_s"] = t_cold / len(Q)
        results["planecal_jacobian_single_call_s"] = t1
        est = ROOT / "target" / "criterion" / "per_touch" / f"ur5_{nominal.n_params}p" / "new" / "estimates.json"
        try:
            ns = json.loads(est.read_text())["median"]["point_estimate"]
            print(f"  (Rust, criterion per_touch/ur5_{nominal.n_params}p, one core, last `cargo bench --bench peers_rust` run: {ns:.0f} ns)")
            results["rust_criterion_per_touch_ns"] = ns
        except (OSError, KeyError, ValueError):
            print(f"  (no criterion result at {est}: run `cargo bench -p planecal-core --bench peers_rust -- per_touch` for the Rust figure)")
    if pin is None:
        print("  [skip] Pinocchio is not installed (`pip install pin`)")
        return
    model = pinocchio_model(pin)
    data = model.createData()
    ee = model.getFrameId("ee_link")
    probe = model.addFrame(pin.Frame("probe", model.frames[ee].parentJoint, ee, model.frames[ee].placement * pin.SE3(np.eye(3), UR5_TOOL), pin.FrameType.OP_FRAME))
    data = model.createData()
    if pc is not None:
        diff = 0.0
        for q in Q[:200]:
            pin.framesForwardKinematics(model, data, q)
            diff = max(diff, float(np.abs(data.oMf[probe].translation - nominal.fk(q)).max()))
        print(f"  FK check: planecal vs Pinocchio probe point, 200 configurations: max |Δ| = {diff:.2e} m")
        results["fk_check_max_diff_m"] = diff
    n = min(len(Q), args.pin_n)
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def regressors():
        for q in Q[:n]:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, probe)
            pin.computeFrameKinematicRegressor(model, data, probe, rf)

    def fk_only():
        for q in Q[:n]:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, probe)

    t, _ = timed(regressors, args.repeats)
    tf, _ = timed(fk_only, args.repeats)
    tl, _ = timed(lambda: [None for _ in Q[:n]], args.repeats)
    pin.forwardKinematics(model, data, Q[0])
    pin.updateFramePlacement(model, data, probe)
    shape = pin.computeFrameKinematicRegressor(model, data, probe, rf).shape
    print(f"  Pinocchio forwardKinematics + updateFramePlacement + computeFrameKinematicRegressor ({shape[0]}×{shape[1]}), Python loop over {n}: {fmt_t(t / n)} per touch")
    print(f"  Pinocchio forwardKinematics + updateFramePlacement alone: {fmt_t(tf / n)} per touch (so the regressor adds {fmt_t((t - tf) / n)}); bare Python loop {fmt_t(tl / n)}")
    results["pinocchio_regressor_s"] = t / n
    results["pinocchio_fk_s"] = tf / n
    if pc is not None:
        print(f"  ratio Pinocchio-from-Python / planecal-batched: {t / n / (results['planecal_jacobian_batched_s']):.1f}×")


def pinocchio_model(pin):
    path = erd_ur5_urdf()
    if path:
        print(f"  Pinocchio model: {path}")
        return pin.buildModelFromUrdf(path)
    print("  Pinocchio model: the inline UR5 joint origins (example-robot-data not found)")
    return pin.buildModelFromXML(UR5_URDF)


# ----------------------------------------------------------------------------------------------
# 2. scipy least_squares on the plane problem
# ----------------------------------------------------------------------------------------------


def section_scipy(pc, scipy_opt, args, results, tmp):
    print("\n== 2. Plane problem: planecal.calibrate vs scipy.optimize.least_squares (UR5, 4 known planes) ==")
    if pc is None:
        print("  [skip] needs planecal (the model, the data and one of the Jacobians come from it): `pip install ./crates/planecal-py`")
        return
    if scipy_opt is None:
        print("  [skip] scipy is not installed (`pip install scipy`): only planecal.calibrate is timed")
    nominal, actual = planecal_models(pc, tmp)
    pls = planes(pc)
    rng_val = np.random.default_rng(777)
    Qv = random_q(rng_val, N_VALIDATION)
    truth = actual.fk(Qv)
    for n in args.sizes:
        rng = np.random.default_rng(100 + n)
        q, idx = touches_on_planes(actual, pls, n, rng)
        q = noisy(rng, q)
        data = pc.DataSet(6, pls)
        for s in range(len(pls)):
            data.add_touches(s, q[idx == s])
        order = np.argsort(idx, kind="stable")  # planecal's rows: the touches in insertion order
        qs, ids = q[order], idx[order]
        reps = args.repeats if n <= 20000 else 1
        t_pc, cal = timed(lambda: pc.calibrate(nominal, data), reps)
        acc_pc = point_errors(cal.model.fk(Qv), truth)
        print(f"  n = {n}: planecal.calibrate {fmt_t(t_pc)} ({cal.termination}, {len(cal.estimated)} of {len(cal.observability.columns)} unknowns estimated, {cal.iterations} iterations); error vs actual {mm(acc_pc)} mm (mean / max)")
        row = {"n": n, "planecal_s": t_pc, "planecal_err_mm": [acc_pc[0] * 1e3, acc_pc[1] * 1e3], "estimated": len(cal.estimated)}
        if scipy_opt is None:
            results.setdefault("scipy_planes", []).append(row)
            continue
        names = nominal.parameter_names
        model = nominal.copy()
        model.set_free_only(cal.estimated)
        cols = [names.index(c) for c in model.free]
        base = nominal.values
        normals = np.array([p.normal for p in pls])[ids]
        offsets = np.array([p.offset for p in pls])[ids]

        def residual(x):
            v = base.copy()
            v[cols] = x
            model.set_values(v)
            return np.einsum("ij,ij->i", normals, model.fk(qs)) + offsets

        def jacobian(x):
            v = base.copy()
            v[cols] = x
            model.set_values(v)
            return np.einsum("ij,ijk->ik", normals, model.point_jacobian(qs, free_only=True))

        x0 = base[cols]
        for label, jac in [("planecal analytic Jacobian", jacobian), ("finite differences (2-point)", "2-point")]:
            if jac == "2-point" and n > args.fd_max:
                print(f"    scipy least_squares lm, {label}: skipped at n = {n} (> --fd-max {args.fd_max})")
                continue
            r_reps = reps if jac != "2-point" or n <= 1000 else 1
            t, sol = timed(lambda: scipy_opt.least_squares(residual, x0, jac=jac, method="lm"), r_reps, warmup=r_reps > 1)
            v = base.copy()
            v[cols] = sol.x
            model.set_values(v)
            acc = point_errors(model.fk(Qv), truth)
            dx = float(np.abs(sol.x - np.array([cal.values[names[c]] for c in cols])).max())
            print(f"    scipy least_squares lm, {label}: {fmt_t(t)} ({sol.nfev} evaluations{'' if sol.njev is None else f', {sol.njev} Jacobians'}, {sol.message.strip()}); error vs actual {mm(acc)} mm; max |x − planecal| {dx:.2e}; {t / t_pc:.1f}× planecal's time")
            row["scipy_" + ("analytic" if jac != "2-point" else "fd")] = {"s": t, "err_mm": [acc[0] * 1e3, acc[1] * 1e3], "max_dx": dx}
        results.setdefault("scipy_planes", []).append(row)


# ----------------------------------------------------------------------------------------------
# 3. FIGAROH vs planecal, point measurements
# ----------------------------------------------------------------------------------------------


def figaroh_run(pin, figaroh_cal, tmp, readings, targets, q_val):
    """FIGAROH's geometric calibration on (readings, targets); returns (times, predictions, info)."""
    import pandas as pd
    import yaml

    n = len(readings)
    folder = pathlib.Path(tempfile.mkdtemp(prefix=f"figaroh-{n}-", dir=tmp))
    csv = folder / "points.csv"
    table = {"x1": targets[:, 0], "y1": targets[:, 1], "z1": targets[:, 2]}
    for j, name in enumerate(UR5_JOINTS):
        table[name] = readings[:, j]
    pd.DataFrame(table).to_csv(csv, index=False)
    cfg = {
        "robot": {"name": "ur5"},
        "tasks": {
            "calibration": {
                "type": "kinematic_calibration",
                "kinematics": {"base_frame": "universe", "tool_frame": "ee_link"},
                "measurements": {"markers": [{"measurable_dof": [True, True, True, False, False, False]}]},
                "parameters": {"calibration_level": "full_params", "outlier_threshold": 0.05},
                "data": {"number_of_samples": n, "source_file": str(csv)},
            }
        },
    }
    cfg_path = folder / "ur5_calibration.yaml"
    cfg_path.write_text(yaml.safe_dump(cfg))
    model = pinocchio_model_quiet(pin)
    robot = types.SimpleNamespace(model=model, data=model.createData(), q0=pin.neutral(model))
    sink = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(sink), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        calib = figaroh_cal.BaseCalibration(robot, str(cfg_path))
        # FIGAROH 1.0.2: unified_to_legacy_config never sets these two keys, and
        # create_param_list reads them (KeyError 'known_baseframe' otherwise).
        calib.calib_config.setdefault("known_baseframe", True)
        calib.calib_config.setdefault("known_tipframe", False)
        t1 = time.perf_counter()
        calib.initialize()
        t2 = time.perf_counter()
        result = calib.solve(enable_logging=False)
        t3 = time.perf_counter()
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    val_cfg = copy.copy(calib.calib_config)
    val_cfg["NbSample"] = len(q_val)
    pred = calc_updated_fkm(calib.model, calib.data, result.x, q_val, val_cfg).reshape(3, -1).T
    info = {
        "params": len(calib.calib_config["param_name"]),
        "success": bool(getattr(result, "success", False)),
        "nfev": int(getattr(result, "nfev", -1)),
        "status": calib.STATUS,
        "message": str(getattr(result, "message", "")),
    }
    return {"construct": t1 - t0, "initialize": t2 - t1, "solve": t3 - t2, "total": t3 - t0}, pred, info


_PIN_MODEL_SAID = False


def pinocchio_model_quiet(pin):
    global _PIN_MODEL_SAID
    if not _PIN_MODEL_SAID:
        _PIN_MODEL_SAID = True
        return pinocchio_model(pin)
    path = erd_ur5_urdf()
    return pin.buildModelFromUrdf(path) if path else pin.buildModelFromXML(UR5_URDF)


def section_figaroh(pc, pin, figaroh_cal, args, results, tmp):
    print("\n== 3. Point-measurement calibration: planecal vs FIGAROH (UR5, probe on ee_link) ==")
    if pc is None:
        print("  [skip] needs planecal for the actual robot and the data: `pip install ./crates/planecal-py`")
        return
    if figaroh_cal is None or pin is None:
        print("  [skip] FIGAROH needs `pip install figaroh pin` (and example-robot-data for the UR5 URDF): only planecal.calibrate is timed")
    nominal, actual = planecal_models(pc, tmp)
    rng_val = np.random.default_rng(778)
    Qv = random_q(rng_val, N_VALIDATION)
    truth = actual.fk(Qv)
    print(f"  nominal model error vs actual: {mm(point_errors(nominal.fk(Qv), truth))} mm (mean / max, {N_VALIDATION} held-out configurations)")
    for n in args.figaroh_sizes:
        rng = np.random.default_rng(200 + n)
        q_true = random_q(rng, n)
        targets = actual.fk(q_true)
        readings = noisy(rng, q_true)
        data = pc.DataSet(6, [])
        data.add_points(readings, targets)
        reps = args.repeats if n <= 20000 else 1
        t_pc, cal = timed(lambda: pc.calibrate(nominal, data), reps)
        acc_pc = point_errors(cal.model.fk(Qv), truth)
        print(f"  n = {n}: planecal.calibrate {fmt_t(t_pc)} ({cal.termination}, {len(cal.estimated)} unknowns estimated, {cal.iterations} iterations); error vs actual {mm(acc_pc)} mm")
        row = {"n": n, "planecal_s": t_pc, "planecal_err_mm": [acc_pc[0] * 1e3, acc_pc[1] * 1e3], "planecal_estimated": len(cal.estimated)}
        if pin is None or figaroh_cal is None:
            results.setdefault("figaroh_points", []).append(row)
            continue
        try:
            f_reps = args.figaroh_repeats if n <= 1000 else 1
            runs = [figaroh_run(pin, figaroh_cal, tmp, readings, targets, Qv) for _ in range(f_reps)]
        except Exception as e:  # say exactly what failed
            print(f"    FIGAROH failed: {type(e).__name__}: {e}")
            row["figaroh_error"] = f"{type(e).__name__}: {e}"
            results.setdefault("figaroh_points", []).append(row)
            continue
        times = {k: statistics.median(r[0][k] for r in runs) for k in runs[0][0]}
        pred, info = runs[-1][1], runs[-1][2]
        acc_f = point_errors(pred, truth)
        ratio = times["total"] / t_pc
        print(
            f"    FIGAROH: {fmt_t(times['total'])} total (config+model {fmt_t(times['construct'])}, initialize {fmt_t(times['initialize'])}, solve {fmt_t(times['solve'])}; "
            f"median of {f_reps}); {info['params']} parameters, {info['status']}, {info['nfev']} evaluations ({info['message']}); error vs actual {mm(acc_f)} mm"
        )
        print(f"    → planecal is {ratio:.0f}× faster (solve alone: {times['solve'] / t_pc:.0f}×); mean error planecal {acc_pc[0] * 1e3:.4f} mm vs FIGAROH {acc_f[0] * 1e3:.4f} mm")
        row.update({"figaroh_s": times, "figaroh_err_mm": [acc_f[0] * 1e3, acc_f[1] * 1e3], "figaroh": info, "ratio_total": ratio, "ratio_solve": times["solve"] / t_pc})
        results.setdefault("figaroh_points", []).append(row)


# ----------------------------------------------------------------------------------------------


# ----------------------------------------------------------------------------------------------
# 4. The ratios of issue 19's table
# ----------------------------------------------------------------------------------------------

KERNEL_CALLS = 1_000_000  # per timing of the Rust kernel: ≈ 0.2–0.5 s
KERNEL_REPEATS = 5


def rust_kernel_ns(binary: pathlib.Path, arm: str, kernel: str):
    """Median ns per call of `touch_kernel ARM KERNEL` over KERNEL_REPEATS runs, or None."""
    if not binary.exists():
        return None
    ns = []
    for _ in range(KERNEL_REPEATS):
        out = subprocess.run([str(binary), arm, kernel, str(KERNEL_CALLS)], capture_output=True, text=True, check=True).stdout
        ns.append(float(re.search(r"([0-9.]+) ns per call", out).group(1)))
    return statistics.median(ns), min(ns), max(ns)


def anchor_ns(path: pathlib.Path):
    """Median (fk+regressor, fk, frame jacobian) ns over the repetitions of a Pinocchio C++ run."""
    reps = re.findall(r"fk\+regressor ([0-9.]+) ns, fk ([0-9.]+) ns, frame jacobian ([0-9.]+) ns", path.read_text())
    if not reps:
        raise ValueError(f"{path}: no line `fk+regressor X ns, fk Y ns, frame jacobian Z ns`")
    return tuple(statistics.median(float(r[i]) for r in reps) for i in range(3))


def section_ratios(args, results):
    print("\n== 4. Issue 19's table: ratios (> 1: planecal faster) ==")
    anchors = {}
    for spec in args.anchor:
        arm, _, path = spec.partition("=")
        anchors[arm] = anchor_ns(pathlib.Path(path))
    rows = []
    kernel = {}
    for arm in ["ur5", "panda"]:
        for k in ["row", "point"]:
            kernel[arm, k] = rust_kernel_ns(args.kernel_bin, arm, k)
    if kernel["ur5", "row"] is None:
        print(f"  (no Rust kernel timer at {args.kernel_bin}: `cargo build --release -p planecal-core --example touch_kernel`)")
    results["rust_kernel_ns"] = {f"{a}_{k}": v for (a, k), v in kernel.items() if v}
    results["anchor_ns"] = anchors
    span = lambda v: f"{v[0]:.0f} ns [{v[1]:.0f}, {v[2]:.0f}]"
    for arm in ["ur5", "panda"]:
        row, point, anchor = kernel[arm, "row"], kernel[arm, "point"], anchors.get(arm)
        if row and anchor:
            rows.append((f"{arm} plane row (1 × n_params), one core", span(row), f"Pinocchio C++ FK + frame regressor {anchor[0]:.0f} ns (FK alone {anchor[1]:.0f} ns)", anchor[0] / row[0]))
        if point and anchor:
            rows.append((f"{arm} full point Jacobian (3 × n_params)", span(point), f"Pinocchio C++ frame Jacobian {anchor[2]:.0f} ns", anchor[2] / point[0]))
    batched = results.get("planecal_jacobian_batched_s")
    if batched and kernel["ur5", "point"]:
        rows.append(("ur5 point Jacobian from Python, batched (10⁴)", f"{batched * 1e9:.0f} ns", f"the Rust kernel {kernel['ur5', 'point'][0]:.0f} ns (target: ratio ≥ 1/1.5)", kernel["ur5", "point"][0] / (batched * 1e9)))
    for r in results.get("scipy_planes", []):
        if "scipy_analytic" in r:
            rows.append((f"ur5, 4 planes, {r['n']} touches, Python calibrate", fmt_t(r["planecal_s"]), f"scipy lm + planecal Jacobian {fmt_t(r['scipy_analytic']['s'])}", r["scipy_analytic"]["s"] / r["planecal_s"]))
    for r in results.get("figaroh_points", []):
        if "figaroh_s" in r:
            rows.append((f"ur5 points, {r['n']}, vs FIGAROH", fmt_t(r["planecal_s"]), f"FIGAROH {fmt_t(r['figaroh_s']['total'])}", r["ratio_total"]))
    if not rows:
        print("  (no figure pairs: install the peers, build the kernel timer, pass --anchor)")
    print("  | work | planecal | peer | ratio |")
    print("  |---|---|---|---|")
    for work, ours, peer, ratio in rows:
        print(f"  | {work} | {ours} | {peer} | {ratio:.2f}× |")
    results["ratios"] = [{"work": w, "planecal": o, "peer": p, "ratio": r} for w, o, p, r in rows]


def main():
    global NOISE
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[120, 10_000], help="touch counts of the scipy section (default 120 10000)")
    ap.add_argument("--figaroh-sizes", type=int, nargs="+", default=[120], help="point counts of the FIGAROH section (default 120)")
    ap.add_argument("--figaroh-10k", action="store_true", help="add 10⁴ points to the FIGAROH section (FIGAROH takes 70–95 s there)")
    ap.add_argument("--anchor", nargs="*", default=[], metavar="ARM=FILE", help="Pinocchio C++ benchmark output per arm (ur5, panda)")
    ap.add_argument("--kernel-bin", type=pathlib.Path, default=ROOT / "target" / "release" / "examples" / "touch_kernel", help="the Rust per-touch kernel timer (benches/touch_kernel.rs)")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure after a warm-up (default 5)")
    ap.add_argument("--figaroh-repeats", type=int, default=3, help="FIGAROH runs at sizes ≤ 1000 (larger: 1)")
    ap.add_argument("--jac-n", type=int, default=10_000, help="configurations for the batched Jacobian")
    ap.add_argument("--pin-n", type=int, default=2000, help="configurations for the Pinocchio loop")
    ap.add_argument("--fd-max", type=int, default=10_000, help="largest size for the finite-difference scipy fit")
    ap.add_argument("--skip", nargs="*", default=[], choices=["jacobian", "scipy", "figaroh"], help="sections to skip")
    ap.add_argument("--joint-noise", type=float, default=NOISE, help="σ of the uniform joint-reading noise, rad (default 50e-6; 0 = exact readings)")
    ap.add_argument("--json", type=pathlib.Path, help="also write the figures to this JSON file")
    args = ap.parse_args()
    if args.figaroh_10k and 10_000 not in args.figaroh_sizes:
        args.figaroh_sizes.append(10_000)
    NOISE = args.joint_noise
    logging.disable(logging.WARNING)
    sys.stdout.reconfigure(line_buffering=True)  # progress shows through pipes

    print(f"compare_peers: {platform.python_implementation()} {platform.python_version()}, {platform.machine()}; {load_avg()}; joint noise σ = {NOISE * 1e6:g} µrad")
    print("peers:")
    pc = load("planecal", "./crates/planecal-py")
    pin = load("pinocchio", "pin")
    scipy_opt = None
    if load("scipy", "scipy") is not None:
        import scipy.optimize as scipy_opt
    figaroh_cal = None
    if load("figaroh", "figaroh") is not None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                import figaroh.calibration as figaroh_cal
        except Exception as e:
            print(f"  [skip] figaroh.calibration does not import: {type(e).__name__}: {e}")
    for name, mod in [("planecal", pc), ("pinocchio", pin), ("scipy", scipy_opt and sys.modules.get("scipy")), ("figaroh", figaroh_cal and sys.modules.get("figaroh"))]:
        if mod is not None:
            print(f"  {name} {getattr(mod, '__version__', '?')}")
    if erd_ur5_urdf() is None:
        print("  [note] example-robot-data not found (`pip install example-robot-data`): Pinocchio uses the inline joint origins")
    if figaroh_cal is not None and pin is None:
        print("  [skip] FIGAROH needs Pinocchio (`pip install pin`)")

    results = {"load_start": os.getloadavg(), "sizes": args.sizes, "figaroh_sizes": args.figaroh_sizes}
    with tempfile.TemporaryDirectory(prefix="compare-peers-") as tmp:
        if "jacobian" not in args.skip:
            section_jacobian(pc, pin, args, results, tmp)
        if "scipy" not in args.skip:
            section_scipy(pc, scipy_opt, args, results, tmp)
        if "figaroh" not in args.skip:
            section_figaroh(pc, pin, figaroh_cal, args, results, tmp)
    section_ratios(args, results)
    results["load_end"] = os.getloadavg()
    print(f"\ndone; {load_avg()}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
        print(f"figures written to {args.json}")


if __name__ == "__main__":
    main()
