#!/bin/sh
# Re-runs every command of docs/real-data.md (MATE from tests/data/mate, CTU Motoman from
# ../shared/data/ctu_motoman_ma1400 converted into $OUT). Run from the workspace root:
#   cargo build -p planecal-cli && sh scripts/real-data.sh
set -e
P=${PLANECAL:-target/debug/planecal}
OUT=${OUT:-/tmp/planecal-real-data}
M=tests/data/mate
mkdir -p "$OUT"
URDF="--urdf $M/mate.urdf --base Base --tip end_effector"
MDATA="--planes $M/planes.toml --touches $M/touches.csv"

echo "### MATE: observe"
$P observe $URDF $MDATA --free 'base.*' --free '*.offset'
echo "### MATE: registration only (base pose in the planes' frame)"
$P calibrate $URDF $MDATA --free 'base.*' --max-length-change 1000
echo "### MATE: base + joint offsets"
$P calibrate $URDF $MDATA --free 'base.*' --free '*.offset' --max-length-change 1000 \
   --out "$OUT/mate_cal.toml" --urdf-out "$OUT/mate_cal.urdf"
echo "### MATE: hold-out (first 7 touches of each plane to fit, last 3 to check)"
{ head -4 $M/touches.csv; tail -n +5 $M/touches.csv | awk '(NR-1)%10<7'; } > "$OUT/mate_fit.csv"
{ head -4 $M/touches.csv; tail -n +5 $M/touches.csv | awk '(NR-1)%10>=7'; } > "$OUT/mate_check.csv"
$P calibrate $URDF --planes $M/planes.toml --touches "$OUT/mate_fit.csv" --free 'base.*' --free '*.offset' \
   --max-length-change 1000 --out "$OUT/mate_fit.toml"
$P verify --model "$OUT/mate_fit.toml" --planes $M/planes.toml --touches "$OUT/mate_check.csv"
echo "### MATE: everything free (the scale collapse)"
$P calibrate $URDF $MDATA --free '*' --max-length-change 1000 --accept-incomplete || true
echo "### MATE: everything free, hold-out"
$P calibrate $URDF --planes $M/planes.toml --touches "$OUT/mate_fit.csv" --free '*' --max-length-change 1000 \
   --accept-incomplete --out "$OUT/mate_fit_all.toml"
$P verify --model "$OUT/mate_fit_all.toml" --planes $M/planes.toml --touches "$OUT/mate_check.csv"
echo "### MATE: the nominal touches' own planes (re-fitted; normals in the JSON)"
$P verify $URDF --planes $M/planes_estimated.toml --touches $M/touches.csv --json | python3 -c '
import json, math, sys
d = json.load(sys.stdin); n = [p["plane"]["normal"] for p in d["planes"]]
ang = lambda a, b: math.degrees(math.acos(min(1.0, abs(sum(x * y for x, y in zip(a, b))))))
print("planarity RMS mm:", [round(r["rms"] * 1e3, 3) for r in d["plane_residuals"]])
print("angles between normals deg: xy %.1f xz %.1f yz %.1f" % (ang(n[0], n[1]), ang(n[0], n[2]), ang(n[1], n[2])))'
echo "### MATE: diagnostic, joint q_1 axis reversed in a scratch copy of the URDF"
awk '/<joint name="q_1"/{f=1} f&&/<axis xyz="0 0 1"\/>/{sub(/0 0 1/,"0 0 -1");f=0} {print}' $M/mate.urdf > "$OUT/mate_q1_reversed.urdf"
$P calibrate --urdf "$OUT/mate_q1_reversed.urdf" --base Base --tip end_effector $MDATA --free 'base.*' --max-length-change 1000

C=$OUT/ctu
python3 scripts/ctu_motoman_to_planecal.py ../shared/data/ctu_motoman_ma1400 "$C"
FREE="--free S.* --free L.* --free U.* --free R.* --free B.* --free T.* --free tool.x --free tool.y --free tool.z"
CDATA="--planes $C/planes.toml --touches $C/touches.csv"
TP=$(cat "$C/leica_tool_point.txt")
echo "### CTU: observe (default tolerance, then above the torso-jitter level)"
$P observe --model "$C/motoman_right.toml" $CDATA $FREE
$P observe --model "$C/motoman_right.toml" $CDATA $FREE --rank-tolerance 1e-4
echo "### CTU: calibrate (gauge S.theta S.d, scale L.a, tool length tool.z T.d held)"
$P calibrate --model "$C/motoman_right.toml" $CDATA $FREE --fix S.theta --fix S.d --fix L.a --fix tool.z --fix T.d \
   --out "$C/cal_full.toml" --planes-out "$C/planes_cal.toml"
echo "### CTU: calibrate joint offsets only"
$P calibrate --model "$C/motoman_right.toml" $CDATA --free L.theta --free U.theta --free R.theta --free B.theta --free T.theta \
   --out "$C/cal_offsets.toml"
for m in motoman_right cal_offsets cal_full; do
  echo "### CTU: verify $m on the held-out plane touches and on the tracker grids"
  $P verify --model "$C/$m.toml" --planes "$C/planes.toml" --touches "$C/touches_leica.csv"
  $P verify --model "$C/$m.toml" --tool-point "$TP" --points "$C/grid_right.csv" --fit-base
  $P verify --model "$C/$m.toml" --tool-point "$TP" --points "$C/grid_right_updated.csv" --fit-base
done
