//! Named calibration parameters: every geometric quantity of a model has a stable name, a kind
//! and a free/fixed flag, so users select what to identify by name.

use serde::{Deserialize, Serialize};

/// Physical kind of a parameter; decides units in reports (m vs rad) and scaling defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamKind {
    /// A length, in metres.
    Length,
    /// An angle, in radians.
    Angle,
}

/// One named parameter of a kinematic model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Stable name, `segment.field` (e.g. `link2.beta`, `base.z`, `tool.x`).
    pub name: String,
    /// Length or angle.
    pub kind: ParamKind,
    /// Current value in SI units.
    pub value: f64,
    /// Whether calibration may change it.
    pub free: bool,
}

/// Matches `name` against a pattern with `*` wildcards (`link*.theta`, `base.*`, `*`).
pub(crate) fn matches_pattern(pattern: &str, name: &str) -> bool {
    fn rec(p: &[u8], n: &[u8]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(b'*'), _) => rec(&p[1..], n) || (!n.is_empty() && rec(p, &n[1..])),
            (Some(a), Some(b)) if a == b => rec(&p[1..], &n[1..]),
            _ => false,
        }
    }
    rec(pattern.as_bytes(), name.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::matches_pattern;

    #[test]
    fn wildcard_patterns() {
        assert!(matches_pattern("link*.theta", "link12.theta"));
        assert!(matches_pattern("*", "base.x"));
        assert!(matches_pattern("base.*", "base.yaw"));
        assert!(!matches_pattern("link*.theta", "link1.alpha"));
        assert!(!matches_pattern("tool.x", "tool.xy"));
    }
}
