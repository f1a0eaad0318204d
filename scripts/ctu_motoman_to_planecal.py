#!/usr/bin/env python3
"""Convert the CTU Motoman MA1400 data (right arm) into planecal's formats (standard library only).

The data (ctu-vras/multirobot-calibration, Stepanova et al., RCIM 73 (2022) 102250) states no
licence: it must not be copied into the project. This script reads it from where it lies
(default ../shared/data/ctu_motoman_ma1400) and writes planecal files to an output directory
OUTSIDE the project (default /tmp/planecal-ctu):

  motoman_right.toml   model file: the nominal standard-DH chain of nominal_dh_from_repo.txt,
                       links E (torso, driven by E_rad), S, L, U, R, B, T; tool = the standard
                       end effector EE1. Link L is written in Hayati form (theta, a, alpha, beta;
                       its nominal d is 0) because axes L and U are parallel (docs/theory.md#kinematic-models).
  planes.toml          three ESTIMATED planes: wall, higher_table, lower_table (no geometry:
                       planecal fits the initial guess through the touches).
  touches.csv          calibration touches: no_leica_{wall,higher,lower}_table{1,2}_5x5 (unique pose_id).
  touches_leica.csv    held-out touches: leica_{wall,higher,lower}_table{1,2}_5x5 (unique pose_id).
                       Both have a `pose` column: consecutive touches whose S, L, U joints agree
                       within POSE_TOLERANCE share a pose (one point of the 5x5 pattern, touched
                       with the T joint turned), so held-out folds keep them together.
  grid_right.csv       laser-tracker grid leica_right_hand_6x6x6 (unique pose_id; poses without a
                       tracker reading dropped): joints + x,y,z of the reflector in the tracker frame.
  grid_right_updated.csv  the larger tracker set updated_leica_dataset (right arm, same columns).
  leica_tool_point.txt the reflector point (tool LR1) in the flange frame, `x,y,z` in m, for
                       `planecal verify --tool-point`.

Each CSV source row is one camera sighting, so rows repeat per pose: rows are taken once per
pose_id, and the joint values of repeated rows are checked to agree.

Usage: python3 scripts/ctu_motoman_to_planecal.py [SRC_DIR] [OUT_DIR]
"""
import csv
import math
import os
import re
import sys

JOINTS = [("E", "E_rad"), ("S", "R_S"), ("L", "R_L"), ("U", "R_U"), ("R", "R_R"), ("B", "R_B"), ("T", "R_T")]
PLANES = ["wall", "higher_table", "lower_table"]
# rad: touches at one point of a 5x5 pattern differ in S, L, U by < 1e-3 rad (the T joint turns
# by ~1.26 rad between them); neighbouring points differ by > 0.04 rad.
POSE_TOLERANCE = 0.01
FILE_STEM = {"wall": "wall_table", "higher_table": "higher_table", "lower_table": "lower_table"}


def number(expr):
    """Evaluates `15*pi/180`, `-pi/2`, `0.354`: numbers, pi, * / + - only."""
    if not re.fullmatch(r"[0-9.\s*/+\-pi]+", expr):
        sys.exit(f"unexpected expression `{expr}` in nominal_dh_from_repo.txt")
    return float(eval(expr, {"__builtins__": {}}, {"pi": math.pi}))


def read_dh(path):
    rows, leica, section = [], None, None
    for line in open(path):
        s = line.strip()
        if s.startswith("rightArm (loadMotoman.m)"):
            section = "right"
            continue
        if s.startswith("leftArm"):
            section = None
        m = re.match(r"rightArm LR1:\s*\[(.*)\]", s)
        if m:
            leica = [number(x) for x in m.group(1).split(",")]
            continue
        if section == "right" and s.startswith("["):
            rows.append([number(x) for x in s[1 : s.index("]")].split(",")])
    if len(rows) != 8 or leica is None:
        sys.exit(f"{path}: expected 8 right-arm rows and the LR1 row, got {len(rows)} rows")
    return rows, leica


def tool_frame(row):
    """DH row [a, d, alpha, theta] as a planecal frame [x, y, z, roll, pitch, yaw]."""
    a, d, alpha, theta = row
    return [a * math.cos(theta), a * math.sin(theta), d, alpha, 0.0, theta]


def write_model(path, rows):
    names = [j for j, _ in JOINTS]
    with open(path, "w") as f:
        f.write("# Yaskawa Motoman MA1400, right arm with torso: nominal standard DH transcribed in\n")
        f.write("# ctu-vras/multirobot-calibration (loadMotoman.m), converted by scripts/ctu_motoman_to_planecal.py.\n")
        f.write("# MRC row [a, d, alpha, theta] -> planecal theta, d, a, alpha; link L in Hayati form (d = 0).\n")
        f.write('name = "motoman_ma1400_right"\nunits = { length = "m", angle = "rad" }\n')
        f.write(f"tool = [{', '.join(repr(v) for v in tool_frame(rows[7]))}]\nfree = []\n")
        for name, (a, d, alpha, theta) in zip(names, rows[:7]):
            f.write(f'\n[[link]]\nname = "{name}"\njoint = "revolute"\n')
            if name == "L":
                if d != 0.0:
                    sys.exit("link L has d != 0: the Hayati form would change the nominal model")
                f.write(f'convention = "hayati"\ntheta = {theta!r}\na = {a!r}\nalpha = {alpha!r}\nbeta = 0.0\n')
            else:
                f.write(f'convention = "dh"\ntheta = {theta!r}\nd = {d!r}\na = {a!r}\nalpha = {alpha!r}\n')


def unique_poses(path):
    poses = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            key = r["pose_id"]
            vals = [r[c] for _, c in JOINTS] + [r["leica_x_m"], r["leica_y_m"], r["leica_z_m"]]
            if key in poses:
                if poses[key] != vals:
                    sys.exit(f"{path}: pose {key} has rows with different joint values")
                continue
            poses[key] = vals
    return list(poses.values())


def write_touches(path, src, prefix, note):
    n = 0
    with open(path, "w", newline="") as f:
        f.write(f"# {note}\n# units: angle=rad\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["plane"] + [j for j, _ in JOINTS] + ["source", "pose"])
        for plane in PLANES:
            for k in (1, 2):
                name = f"{prefix}{FILE_STEM[plane]}{k}_5x5_dataset.csv"
                first = None
                for i, vals in enumerate(unique_poses(os.path.join(src, name))):
                    arm = [float(v) for v in vals[1:4]]
                    if first is None or max(abs(a - b) for a, b in zip(arm, first[1])) >= POSE_TOLERANCE:
                        first = (i, arm)
                    w.writerow([plane] + vals[:7] + [name, f"{name}:{first[0]}"])
                    n += 1
    return n


def main(src, out):
    os.makedirs(out, exist_ok=True)
    rows, leica = read_dh(os.path.join(src, "nominal_dh_from_repo.txt"))
    write_model(os.path.join(out, "motoman_right.toml"), rows)
    with open(os.path.join(out, "planes.toml"), "w") as f:
        f.write("# Three unknown planes of the CTU Motoman data: a vertical wall and two parallel table heights.\n")
        f.write('units = { length = "m" }\n')
        for p in PLANES:
            f.write(f'\n[[plane]]\nname = "{p}"\nestimated = true\n')
    nt = write_touches(os.path.join(out, "touches.csv"), src, "no_leica_", "CTU Motoman MA1400 right arm, plane contacts without tracker (no_leica_*), one row per pose")
    nl = write_touches(os.path.join(out, "touches_leica.csv"), src, "leica_", "CTU Motoman MA1400 right arm, plane contacts with tracker (leica_*), one row per pose")
    counts = []
    for src_name, out_name in (("leica_right_hand_6x6x6_dataset.csv", "grid_right.csv"), ("updated_leica_dataset.csv", "grid_right_updated.csv")):
        grid = unique_poses(os.path.join(src, src_name))
        kept = [v for v in grid if not any(x.lower() == "nan" for x in v[7:])]
        with open(os.path.join(out, out_name), "w", newline="") as f:
            f.write(f"# CTU Motoman MA1400 right arm, laser-tracker readings {src_name} ({len(kept)} of {len(grid)} poses have a reading)\n")
            f.write("# units: angle=rad, length=m\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow([j for j, _ in JOINTS] + ["x", "y", "z"])
            w.writerows(kept)
        counts.append(len(kept))
    tp = tool_frame(leica)
    with open(os.path.join(out, "leica_tool_point.txt"), "w") as f:
        f.write(f"{tp[0]!r},{tp[1]!r},{tp[2]!r}\n")
    print(f"wrote {out}: model, 3 estimated planes, {nt} touches, {nl} held-out touches, {counts[0]} + {counts[1]} tracker points; Leica tool point {tp[0]:.6f},{tp[1]:.6f},{tp[2]:.6f} m")


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) > 2 or any(a in ("-h", "--help") for a in args):
        sys.exit(__doc__)
    main(args[0] if args else "../shared/data/ctu_motoman_ma1400", args[1] if len(args) > 1 else "/tmp/planecal-ctu")
