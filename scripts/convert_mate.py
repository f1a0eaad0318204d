#!/usr/bin/env python3
"""Convert FIGAROH's MATE plane touches into planecal's log formats (standard library only).

Input (FIGAROH examples/mate/data, Apache-2.0, copyright 2021-2026 Thanh Nguyen / CNRS, Toward SAS):
  10_points_x.csv, 10_points_y.csv, 10_points_z.csv — header `<x1|y1|z1>,q_1,q_2,q_3`; the first
  column is the constant coordinate of the touched axis-aligned plane (m), the joints are in degrees.
Output:
  touches.csv — planecal touch log: `# units: angle=deg`, columns `plane,q_1,q_2,q_3`
                (joint values copied verbatim, one row per touch, in file order x, y, z);
  planes.toml — three known planes x = c, y = c, z = c (normal along the axis, offset −c, in m).

Usage: python3 scripts/convert_mate.py ../shared/data/mate_planes tests/data/mate
"""
import csv
import os
import sys


def main(src, dst):
    os.makedirs(dst, exist_ok=True)
    rows, planes = [], []
    for axis in "xyz":
        with open(os.path.join(src, f"10_points_{axis}.csv"), newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            if header != [f"{axis}1", "q_1", "q_2", "q_3"]:
                sys.exit(f"10_points_{axis}.csv: unexpected header {header}")
            consts = set()
            for r in reader:
                if not r:
                    continue
                consts.add(r[0])
                rows.append([f"{axis}_plane"] + r[1:])
            if len(consts) != 1:
                sys.exit(f"10_points_{axis}.csv: the plane coordinate is not constant: {sorted(consts)}")
            planes.append((axis, consts.pop()))
    with open(os.path.join(dst, "touches.csv"), "w", newline="") as f:
        f.write("# MATE 3-DOF arm: 10 touches on each of three known planes. Converted by scripts/convert_mate.py\n")
        f.write("# from FIGAROH examples/mate/data/10_points_{x,y,z}.csv (Apache-2.0, (c) 2021-2026 Thanh Nguyen / CNRS, Toward SAS).\n")
        f.write("# units: angle=deg\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["plane", "q_1", "q_2", "q_3"])
        w.writerows(rows)
    normal = {"x": "[1, 0, 0]", "y": "[0, 1, 0]", "z": "[0, 0, 1]"}
    with open(os.path.join(dst, "planes.toml"), "w") as f:
        f.write("# The three known, axis-aligned planes of FIGAROH's MATE example (x = 0.3044, y = -0.43791,\n")
        f.write("# z = -0.004 m), in the frame the planes were measured in (not the robot's base frame).\n")
        f.write("# Converted by scripts/convert_mate.py (Apache-2.0 data, see NOTICE.md).\n")
        f.write('units = { length = "m" }\n')
        for axis, c in planes:
            off = c[1:] if c.startswith("-") else "-" + c
            f.write(f'\n[[plane]]\nname = "{axis}_plane"\nnormal = {normal[axis]}\noffset = {off}\n')
    print(f"wrote {len(rows)} touches and {len(planes)} planes to {dst}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
