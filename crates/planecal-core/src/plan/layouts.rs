//! Ranking plate layouts by their plans: each layout is planned with the same options, a layout
//! whose planned data leave the calibration incomplete is rejected with the observability
//! report's reason, the others are ranked by predicted accuracy.

use serde::{Deserialize, Serialize};

use super::{Plan, PlanOptions, plan};
use crate::error::{Error, Result};
use crate::measure::PlaneEntry;
use crate::model::Model;

/// One plate layout to compare.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayoutCandidate {
    /// Name used in the ranking.
    pub name: String,
    /// The planes of the layout.
    pub planes: Vec<PlaneEntry>,
}

/// A layout's place in the ranking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayoutRank {
    /// The layout's name.
    pub name: String,
    /// Its plan (absent when it could not be planned).
    pub plan: Option<Plan>,
    /// Why it is rejected: a direction its planned data cannot identify (from the observability
    /// report), or why no plan could be made (an unreachable plate).
    pub rejected: Option<String>,
}

/// Plans every layout with `options` and ranks them: accepted layouts by predicted mean error
/// (best first), then the rejected ones in input order. `progress` is called
/// [`super::progress_steps`] times per layout. Fails only on errors that are not about a
/// layout (invalid options, names that repeat).
pub fn rank_layouts(
    model: &Model,
    layouts: &[LayoutCandidate],
    options: &PlanOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<LayoutRank>> {
    options.validate()?;
    for (i, l) in layouts.iter().enumerate() {
        if layouts[..i].iter().any(|o| o.name == l.name) {
            return Err(Error::Data(format!("two layouts are named `{}`", l.name)));
        }
    }
    let mut ranks: Vec<LayoutRank> = vec![];
    for l in layouts {
        let rank = match plan(model, &l.planes, options, progress) {
            Ok(p) => {
                let incomplete: Vec<String> = p
                    .observability
                    .lost
                    .iter()
                    .filter(|d| d.kind.is_incomplete())
                    .map(|d| format!("{} — {} ({})", d.parameter, d.description, d.kind))
                    .collect();
                let rejected = (!incomplete.is_empty()).then(|| incomplete.join("; "));
                LayoutRank { name: l.name.clone(), plan: Some(p), rejected }
            }
            Err(e @ (Error::Plane { .. } | Error::Data(_) | Error::Numerical(_))) => {
                LayoutRank { name: l.name.clone(), plan: None, rejected: Some(e.to_string()) }
            }
            Err(e) => return Err(e),
        };
        ranks.push(rank);
    }
    let key = |r: &LayoutRank| match (&r.plan, &r.rejected) {
        (Some(p), None) => p.predicted.mean,
        _ => f64::INFINITY,
    };
    // A stable sort keeps the rejected ones (all infinite) in input order.
    ranks.sort_by(|a, b| key(a).total_cmp(&key(b)));
    Ok(ranks)
}

/// The planes of a planes file as a plan needs them: every plane with its pose (for an
/// estimated plane, the guessed pose the touches are drawn on).
pub fn planes_for_plan(file: &crate::io::PlanesFile) -> Result<Vec<PlaneEntry>> {
    file.planes
        .iter()
        .map(|r| match r.plane {
            Some(plane) => Ok(PlaneEntry { name: r.name.clone(), plane, estimated: r.estimated }),
            None => Err(Error::Input {
                path: file.path.clone(),
                line: r.line,
                field: format!("plane[{}].normal", r.name),
                message: "a plan draws touches on the plane, so an estimated plane needs its guessed pose (`normal` + `offset`, `normal` + `point`, or `points`)".into(),
            }),
        })
        .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayouts {
    #[serde(rename = "layout", default)]
    layouts: Vec<toml::Spanned<RawLayout>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    name: String,
    planes: std::path::PathBuf,
}

/// Reads a layouts file (TOML): `[[layout]]` tables, each with a `name` and `planes`, the path of
/// a planes file (relative to the layouts file). Errors name the file, line and key.
pub fn load_layouts(path: &std::path::Path) -> Result<Vec<LayoutCandidate>> {
    use crate::io::planes::key_at_line;
    use crate::io::{MESSAGE_CHARS, cut, input_err, line_of_offset, load_planes_file, read_text};
    let text = read_text(path)?;
    let raw: RawLayouts = toml::from_str(&text).map_err(|e| {
        let line = e.span().map_or(0, |s| line_of_offset(&text, s.start));
        input_err(
            path,
            line,
            key_at_line(&text, line).unwrap_or_else(|| "toml".into()),
            cut(e.message().trim(), MESSAGE_CHARS),
        )
    })?;
    if raw.layouts.is_empty() {
        return Err(input_err(path, 0, "layout", "the layouts file defines no `[[layout]]`"));
    }
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let mut out: Vec<LayoutCandidate> = vec![];
    for l in &raw.layouts {
        let line = line_of_offset(&text, l.span().start);
        let l = l.get_ref();
        if out.iter().any(|o| o.name == l.name) {
            return Err(input_err(path, line, format!("layout[{}].name", l.name), "two layouts have this name"));
        }
        let file = load_planes_file(&dir.join(&l.planes))?;
        out.push(LayoutCandidate { name: l.name.clone(), planes: planes_for_plan(&file)? });
    }
    Ok(out)
}
