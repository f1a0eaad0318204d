//! The CTU Motoman MA1400 data converted to planecal's formats, for the tests that read it
//! from `../shared` (never copied into the project): the Rust twin of
//! `scripts/ctu_motoman_to_planecal.py`.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// `../shared/data/ctu_motoman_ma1400` beside the checkout, if present; `PLANECAL_CTU_DATA`
/// names another place (a worktree that is not beside `../shared`).
pub fn data_dir() -> Option<PathBuf> {
    let d = std::env::var_os("PLANECAL_CTU_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ctu_motoman_ma1400"));
    d.join("nominal_dh_from_repo.txt").exists().then_some(d)
}

/// rad: touches at one point of a 5×5 pattern differ in S, L, U by < 1e-3 rad (the T joint
/// turns by ~1.26 rad between them), neighbouring points by > 0.04 rad: within this, one pose.
pub const POSE_TOLERANCE: f64 = 0.01;

/// `15*pi/180`, `-pi/2`, `0.354`: a product/quotient of numbers and `pi`.
fn eval(expr: &str) -> f64 {
    let e = expr.trim();
    let (sign, e) = if let Some(r) = e.strip_prefix('-') { (-1.0, r) } else { (1.0, e) };
    let mut value = 1.0;
    let mut div = false;
    for tok in e.split_inclusive(['*', '/']) {
        let (t, op) = match tok.chars().last() {
            Some(c @ ('*' | '/')) => (&tok[..tok.len() - 1], Some(c)),
            _ => (tok, None),
        };
        let x = if t.trim() == "pi" { PI } else { t.trim().parse::<f64>().unwrap_or_else(|_| panic!("`{expr}`")) };
        value = if div { value / x } else { value * x };
        div = op == Some('/');
    }
    sign * value
}

/// Same conversion as scripts/ctu_motoman_to_planecal.py: `model.toml` (nominal standard DH, link
/// L in Hayati form, tool EE1), `planes.toml` (three estimated planes), `touches.csv` (the
/// `no_leica_*` touches, one row per pose_id, with a `pose` column: consecutive touches whose
/// S, L, U agree within [`POSE_TOLERANCE`] share a pose), `touches_leica.csv` (the `leica_*` touches, held
/// out), `grid.csv` and `updated.csv` (the tracker sets, poses without a reading dropped).
/// Returns the Leica reflector point LR1 in the flange frame.
pub fn convert(src: &Path, out: &Path) -> [f64; 3] {
    let text = std::fs::read_to_string(src.join("nominal_dh_from_repo.txt")).unwrap();
    let (mut rows, mut leica, mut section) = (Vec::<Vec<f64>>::new(), vec![], false);
    for line in text.lines().map(str::trim) {
        if line.starts_with("rightArm (loadMotoman.m)") {
            section = true;
            continue;
        }
        if line.starts_with("leftArm") {
            section = false;
        }
        let inner =
            |l: &str| l[l.find('[').unwrap() + 1..l.find(']').unwrap()].split(',').map(eval).collect::<Vec<f64>>();
        if line.starts_with("rightArm LR1:") {
            leica = inner(line);
        } else if section && line.starts_with('[') {
            rows.push(inner(line));
        }
    }
    assert_eq!(rows.len(), 8, "nominal_dh_from_repo.txt: right-arm rows");
    let mut m = String::from("name = \"motoman_ma1400_right\"\nunits = { length = \"m\", angle = \"rad\" }\n");
    let (a, d, alpha, theta) = (rows[7][0], rows[7][1], rows[7][2], rows[7][3]);
    m += &format!(
        "tool = [{:?}, {:?}, {d:?}, {alpha:?}, 0.0, {theta:?}]\nfree = []\n",
        a * theta.cos(),
        a * theta.sin()
    );
    for (name, r) in ["E", "S", "L", "U", "R", "B", "T"].iter().zip(&rows) {
        let (a, d, alpha, theta) = (r[0], r[1], r[2], r[3]);
        m += &if *name == "L" {
            assert_eq!(d, 0.0);
            format!(
                "\n[[link]]\nname = \"L\"\njoint = \"revolute\"\nconvention = \"hayati\"\ntheta = {theta:?}\na = {a:?}\nalpha = {alpha:?}\nbeta = 0.0\n"
            )
        } else {
            format!(
                "\n[[link]]\nname = \"{name}\"\njoint = \"revolute\"\nconvention = \"dh\"\ntheta = {theta:?}\nd = {d:?}\na = {a:?}\nalpha = {alpha:?}\n"
            )
        };
    }
    std::fs::write(out.join("model.toml"), m).unwrap();
    let mut p = String::from("units = { length = \"m\" }\n");
    for name in ["wall", "higher_table", "lower_table"] {
        p += &format!("[[plane]]\nname = \"{name}\"\nestimated = true\n");
    }
    std::fs::write(out.join("planes.toml"), p).unwrap();
    let cols = ["E_rad", "R_S", "R_L", "R_U", "R_R", "R_B", "R_T", "leica_x_m", "leica_y_m", "leica_z_m"];
    let unique = |file: &str| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(src.join(file)).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let idx: Vec<usize> = cols.iter().map(|c| header.iter().position(|h| h == c).unwrap()).collect();
        let id = header.iter().position(|h| *h == "pose_id").unwrap();
        let mut seen = std::collections::HashMap::new();
        let mut order = vec![];
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            let vals: Vec<String> = idx.iter().map(|&i| f[i].to_string()).collect();
            match seen.get(f[id]) {
                Some(prev) => assert_eq!(prev, &vals, "{file}: pose {} differs between its rows", f[id]),
                None => {
                    seen.insert(f[id].to_string(), vals.clone());
                    order.push(vals);
                }
            }
        }
        order
    };
    for (out_name, prefix) in [("touches.csv", "no_leica_"), ("touches_leica.csv", "leica_")] {
        let mut t = String::from("# units: angle=rad\nplane,E,S,L,U,R,B,T,pose\n");
        for (plane, stem) in [("wall", "wall_table"), ("higher_table", "higher_table"), ("lower_table", "lower_table")]
        {
            for k in [1, 2] {
                let file = format!("{prefix}{stem}{k}_5x5_dataset.csv");
                let mut first: Option<(usize, Vec<f64>)> = None;
                for (i, v) in unique(&file).iter().enumerate() {
                    let arm: Vec<f64> = v[1..4].iter().map(|x| x.parse().unwrap()).collect();
                    if first
                        .as_ref()
                        .is_none_or(|(_, f)| f.iter().zip(&arm).any(|(a, b)| (a - b).abs() >= POSE_TOLERANCE))
                    {
                        first = Some((i, arm));
                    }
                    t += &format!("{plane},{},{file}:{}\n", v[..7].join(","), first.as_ref().unwrap().0);
                }
            }
        }
        std::fs::write(out.join(out_name), t).unwrap();
    }
    for (src_name, out_name) in
        [("leica_right_hand_6x6x6_dataset.csv", "grid.csv"), ("updated_leica_dataset.csv", "updated.csv")]
    {
        let mut g = String::from("# units: angle=rad, length=m\nE,S,L,U,R,B,T,x,y,z\n");
        for v in unique(src_name).iter().filter(|v| !v[7..].iter().any(|x| x.eq_ignore_ascii_case("nan"))) {
            g += &format!("{}\n", v.join(","));
        }
        std::fs::write(out.join(out_name), g).unwrap();
    }
    let (a, d, theta) = (leica[0], leica[1], leica[3]);
    [a * theta.cos(), a * theta.sin(), d]
}
