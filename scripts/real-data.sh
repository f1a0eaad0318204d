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
echo "### MATE: the diagnosis of the joint conventions (names q_1 reversed)"
$P observe $URDF $MDATA
J="--joints $M/joints.toml"
echo "### MATE: with the declared convention: base only, base + joint offsets"
$P calibrate $URDF $MDATA $J --free 'base.*'
$P calibrate $URDF $MDATA $J --free 'base.*' --free '*.offset'
echo "### MATE: with the declared convention, hold-out (7 to fit, 3 to check) and the nominal on the check touches"
$P calibrate $URDF --planes $M/planes.toml --touches "$OUT/mate_fit.csv" $J --free 'base.*' --free '*.offset' \
   --out "$OUT/mate_conv_fit.toml"
$P verify --model "$OUT/mate_conv_fit.toml" --planes $M/planes.toml --touches "$OUT/mate_check.csv" $J
$P verify $URDF --planes $M/planes.toml --touches "$OUT/mate_check.csv" $J
echo "### MATE: with the declared convention, model selection and guard (lopo: exit 3 expected; kfold)"
$P calibrate $URDF $MDATA $J --free 'base.*' --free '*.offset' --select --holdout lopo || echo "exit $?"
$P calibrate $URDF $MDATA $J --free 'base.*' --free '*.offset' --select --holdout kfold || echo "exit $?"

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

# ---------------------------------------------------------------------------------------------
# Model selection on the CTU plane contacts, checked on the laser tracker (docs/model-selection.md).
# `calibrate --select` exits with 3 when the guard fires (nothing written); the exit codes are
# printed, not treated as failures. --force writes the chosen model anyway, for the tracker check.
echo "### CTU selection: candidate ladder (gauge S.theta S.d E.*, scale L.a, tool length tool.z T.d held out)"
OFF="L.theta,U.theta,R.theta,B.theta,T.theta"
TOOL="$OFF,tool.x,tool.y"
LEN="$TOOL,S.a,U.a,U.d,R.a,R.d,B.a,B.d"
FULLSET="$LEN,S.alpha,L.alpha,L.beta,U.alpha,R.alpha,B.alpha"
LADDER="--candidate $OFF --candidate $TOOL --candidate $LEN --candidate $FULLSET"
for h in kfold lopo; do
  echo "### CTU selection: --holdout $h"
  rc=0; $P calibrate --model "$C/motoman_right.toml" $CDATA $LADDER --holdout $h --out "$C/select_$h.toml" || rc=$?
  echo "exit code $rc (3: the guard fired, nothing written)"
  $P calibrate --model "$C/motoman_right.toml" $CDATA $LADDER --holdout $h --force --out "$C/select_${h}_forced.toml" > /dev/null
done
echo "### CTU selection: the ladder stopped at + tool (refused under both schemes: the leave-one-plane-out vote attests too little)"
for h in kfold lopo; do
  rc=0; $P calibrate --model "$C/motoman_right.toml" $CDATA --candidate "$OFF" --candidate "$TOOL" --holdout $h --out "$C/select2_$h.toml" || rc=$?
  echo "exit code $rc"
done
echo "### CTU selection: the default ladder of the free set, gauge/scale/tool length held (--fix)"
HOLD="--fix S.theta --fix S.d --fix L.a --fix tool.z --fix T.d"
for h in kfold lopo; do
  rc=0; $P calibrate --model "$C/motoman_right.toml" $CDATA $FREE $HOLD --select --holdout $h || rc=$?
  echo "exit code $rc"
done
$P calibrate --model "$C/motoman_right.toml" $CDATA $FREE $HOLD --select --force --out "$C/select_default_forced.toml" > /dev/null
echo "### CTU selection: the default ladder with nothing held, at the default rank tolerance and at 1e-4"
for tol in 1e-8 1e-4; do
  for h in kfold lopo; do
    rc=0; $P calibrate --model "$C/motoman_right.toml" $CDATA $FREE --select --holdout $h --rank-tolerance $tol || rc=$?
    echo "exit code $rc"
  done
done
$P calibrate --model "$C/motoman_right.toml" $CDATA $FREE --select --force --out "$C/select_nothing_held.toml" > /dev/null
echo "### CTU selection on point data: the 6x6x6 tracker grid, reflector LR1 as the tool, base free in every candidate, 10-fold over poses"
GB="base.*"; GOFF="$GB,L.theta,U.theta,R.theta,B.theta"; GARM="$GOFF,S.a,U.a,U.d,R.a,R.d"; GWR="$GARM,B.a,B.d"
GTW="$GWR,S.alpha,L.alpha,L.beta,U.alpha,R.alpha,B.alpha"
rc=0; $P calibrate --model "$C/motoman_right.toml" --tool-point "$TP" --points "$C/grid_right.csv" \
  --candidate "$GOFF" --candidate "$GARM" --candidate "$GWR" --candidate "$GTW" --force --out "$C/select_grid_forced.toml" || rc=$?
echo "exit code $rc"
echo "### CTU selection: every candidate fitted on all touches"
i=0
for set in "$OFF" "$TOOL" "$LEN" "$FULLSET"; do
  i=$((i + 1))
  $P calibrate --model "$C/motoman_right.toml" $CDATA $(echo "--free $set" | sed 's/,/ --free /g') --out "$C/cand$i.toml" > "$C/cand$i.txt"
  grep '^fit:' "$C/cand$i.txt"
done
echo "### CTU selection: gross outliers of the updated tracker set (nominal model registered; > 5x median; repeated until none)"
python3 - "$P" "$C" "$TP" <<'PY'
import json, statistics, subprocess, sys
p, c, tp = sys.argv[1:]
lines = open(f"{c}/grid_right_updated.csv").read().splitlines()
head, body = lines[:3], lines[3:]
keep = list(range(len(body)))
while True:
    out = f"{c}/grid_right_updated_clean.csv"
    open(out, "w").write("\n".join(head + [body[i] for i in keep]) + "\n")
    d = json.loads(subprocess.run([p, "verify", "--model", f"{c}/motoman_right.toml", "--tool-point", tp, "--points", out, "--fit-base", "--json"], capture_output=True, text=True, check=True).stdout)
    e = [q["norm"] for q in d["points"]]
    limit = 5 * statistics.median(e)
    bad = [(k, x) for k, x in zip(keep, e) if x > limit]
    if not bad:
        break
    for k, x in bad:
        print(f"dropped grid_right_updated.csv:{k + 4}: {x * 1e3:.3f} mm > 5 x median {limit / 5 * 1e3:.3f} mm")
    keep = [k for k in keep if k not in {b for b, _ in bad}]
print(f"kept {len(keep)} of {len(body)} points -> {out}")
PY
for m in motoman_right cand1 cand2 cand3 cand4 select_kfold_forced select_lopo_forced select2_kfold select_default_forced select_nothing_held select_grid_forced; do
  [ -f "$C/$m.toml" ] || { echo "### CTU selection: $m.toml not written"; continue; }
  echo "### CTU selection: tracker check of $m (6x6x6 grid, then the cleaned updated set)"
  $P verify --model "$C/$m.toml" --tool-point "$TP" --points "$C/grid_right.csv" --fit-base --worst 0 | grep -A2 '^point errors'
  $P verify --model "$C/$m.toml" --tool-point "$TP" --points "$C/grid_right_updated_clean.csv" --fit-base --worst 0 | grep -A2 '^point errors'
done
echo "### CTU selection: reference, a tracker calibration (base, reflector, offsets + lengths on the odd poses of the cleaned updated set, checked on the even ones)"
python3 - "$P" "$C" "$TP" <<'PY'
import json, subprocess, sys
p, c, tp = sys.argv[1:]
lines = open(f"{c}/grid_right_updated_clean.csv").read().splitlines()
head, body = lines[:3], lines[3:]
open(f"{c}/tracker_fit.csv", "w").write("\n".join(head + body[0::2]) + "\n")
open(f"{c}/tracker_check.csv", "w").write("\n".join(head + body[1::2]) + "\n")
run = lambda *a: json.loads(subprocess.run([p, *a, "--json"], capture_output=True, text=True, check=True).stdout)
base = run("verify", "--model", f"{c}/motoman_right.toml", "--tool-point", tp, "--points", f"{c}/tracker_fit.csv", "--fit-base")["fit_base"]["base"]
start = sum((["--set", f"base.{n}={v!r}"] for n, v in zip(["x", "y", "z", "roll", "pitch", "yaw"], base)), [])
for name, free in (("offsets", "L.theta U.theta R.theta B.theta"), ("offsets + lengths", "L.theta U.theta R.theta B.theta S.a L.a U.a U.d R.a R.d B.a B.d")):
    args = sum((["--free", f] for f in free.split() + ["base.*", "tool.x", "tool.y", "tool.z"]), [])
    d = run("calibrate", "--model", f"{c}/motoman_right.toml", "--tool-point", tp, *start, "--points", f"{c}/tracker_fit.csv", *args, "--out", f"{c}/tracker_cal.toml")
    ch = {q["name"]: q["change"] for q in d["parameters"]}
    held = run("verify", "--model", f"{c}/tracker_cal.toml", "--points", f"{c}/tracker_check.csv", "--fit-base")["point_errors"]["rms"]
    grid = run("verify", "--model", f"{c}/tracker_cal.toml", "--points", f"{c}/grid_right.csv", "--fit-base")["point_errors"]["rms"]
    nom = run("verify", "--model", f"{c}/motoman_right.toml", "--tool-point", tp, "--points", f"{c}/tracker_check.csv", "--fit-base")["point_errors"]["rms"]
    offs = ", ".join(f"{k} {ch[k] * 57.29578:+.3f} deg" for k in free.split() if k.endswith("theta"))
    print(f"{name}: fit RMS {d['calibration']['residuals_after'][0]['rms'] * 1e3:.3f} mm; even poses {held * 1e3:.3f} mm (nominal {nom * 1e3:.3f}); 6x6x6 grid {grid * 1e3:.3f} mm; {offs}")
PY
