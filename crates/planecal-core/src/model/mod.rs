//! Kinematic models of serial arms: a base frame, a chain of links, a tool frame, and the named
//! parameter vector that calibration changes.

mod builtin;
mod link;
mod params;

pub use builtin::{PUMA_STUDY_PARAMETERS, PumaOptions, PumaRow0, puma560, scara_rrp};
pub use link::{JointType, Link, LinkGeometry};
use params::matches_pattern;
pub use params::{ParamKind, Parameter};

pub(crate) use link::{Axis, Elementary};

use std::sync::Arc;

use crate::error::{Error, Result};

/// A joint of the chain: its link's name, type and limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name of the link this joint drives.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointType,
    /// `(lower, upper)`; infinite when unlimited.
    pub limits: (f64, f64),
}

/// A contiguous group of parameters that belong to one link (or the base or the tool).
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// The link's name.
    pub name: String,
    /// The input description of the link (its geometry values are the nominal ones).
    pub link: Link,
    /// Indices of the segment's parameters.
    pub params: std::ops::Range<usize>,
}

/// A serial-chain model: structure, names and kinds, nominal parameter values, joint limits and
/// the default free set.
///
/// The chain is `base · link₁(q₁) · … · linkₙ(qₙ) · tool`, and the measured point is the tool
/// frame's origin. The base and tool are 6-parameter frames (`base.x … base.yaw`, `tool.x …
/// tool.yaw`), fixed unless freed.
///
/// The algorithms of [`crate::kinematics`] take the parameter vector explicitly (a plain
/// `&[f64]`, one value per parameter in [`Model::parameters`] order): a fit moves it
/// every iteration, and building a model per iteration would copy names and links for nothing,
/// while a dedicated vector type would add nothing a slice does not check by its length.
/// [`Model::values`] is the model's own (nominal or calibrated) vector. The motion list
/// is shared by clones (an `Arc`), which is how a [`crate::kinematics::Workspace`] recognises the
/// structure it is compiled for.
///
/// A model is immutable once built: [`Model::with_values`], [`Model::with_value`],
/// [`Model::with_free`] and [`Model::with_free_only`] return a new model that shares the
/// structure. So a workspace compiled for a model stays valid as long as the model lives, one
/// model can be shared across threads (a rayon sweep, the Python layer) without a lock, and a
/// calibration result owns its calibrated model without anyone changing it underneath. Everything
/// is behind an `Arc`, so a clone costs a few reference counts, whatever the chain's length; a
/// `with_*` call copies the parameter list once (names included), never the links or motions.
///
/// The free set is part of the model although calibration, not geometry, uses it: a model file
/// stores it (the parameters its author meant to identify), and the built-in and URDF models come
/// with a sensible default. A fit takes it from the model it is given; derive a model with another
/// free set ([`Model::with_free_only`]) to identify something else.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// What never changes for models derived from one another: name, segments, joints.
    structure: Arc<Structure>,
    /// The parameters (name, kind, value, free flag), in chain order.
    params: Arc<[Parameter]>,
    /// The parameters' values, in their order: the nominal parameter vector the algorithms of
    /// [`crate::kinematics`] take, kept beside `params` so it is lent without a copy.
    values: Arc<[f64]>,
    /// The elementary motions, one per parameter. Shared by clones: a
    /// [`crate::kinematics::Workspace`] tells the structure it is compiled for by this pointer.
    pub(crate) motions: Arc<[Elementary]>,
}

/// The part of a [`Model`] no `with_*` method changes, shared by every model derived from it.
#[derive(Debug, PartialEq)]
struct Structure {
    name: String,
    segments: Vec<Segment>,
    joints: Vec<Joint>,
}

impl Model {
    /// Builds a model from base pose, links and tool pose (`[x, y, z, roll, pitch, yaw]`, SI).
    /// Every parameter starts fixed; free them by name with [`Model::with_free`].
    pub fn new(name: &str, base: [f64; 6], links: Vec<Link>, tool: [f64; 6]) -> Result<Self> {
        let frame = |name: &str, p: [f64; 6]| {
            Link::frame(name, JointType::Fixed, [p[0], p[1], p[2]], [p[3], p[4], p[5]], [0.0, 0.0, 1.0])
        };
        let mut all = Vec::with_capacity(links.len() + 2);
        all.push(frame("base", base));
        all.extend(links);
        all.push(frame("tool", tool));

        let (mut params, mut motions, mut segments, mut joints) =
            (vec![], vec![], Vec::<Segment>::new(), Vec::<Joint>::new());
        // A set of the names so far: a scan of the segments per link made a 20 000-joint URDF
        // load quadratic.
        let mut names = std::collections::HashSet::new();
        for link in all {
            if !names.insert(link.name.clone()) {
                return Err(Error::Model(format!("two links are named `{}`", link.name)));
            }
            if link.name.is_empty() || link.name.contains(['.', '*', ' ']) {
                return Err(Error::Model(format!(
                    "link name `{}` must be non-empty without '.', '*' or spaces",
                    link.name
                )));
            }
            let joint = (link.joint != JointType::Fixed).then_some(joints.len());
            let fields = link::expand(&link, joint).map_err(|e| Error::Model(format!("link `{}`: {e}", link.name)))?;
            let start = params.len();
            for f in fields {
                let name = format!("{}.{}", link.name, f.suffix);
                crate::error::finite(|| format!("parameter `{name}`"), f.value)?;
                params.push(Parameter { name, kind: f.kind, value: f.value, free: false });
                motions.push(f.motion);
            }
            if joint.is_some() {
                let limits = link.limits.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                if limits.0.is_nan() || limits.1.is_nan() || limits.0 > limits.1 {
                    return Err(Error::Model(format!(
                        "link `{}`: joint limits {limits:?} are not an interval",
                        link.name
                    )));
                }
                joints.push(Joint { name: link.name.clone(), kind: link.joint, limits });
            }
            let end = params.len();
            segments.push(Segment { name: link.name.clone(), link, params: start..end });
        }
        let structure = Arc::new(Structure { name: name.into(), segments, joints });
        let values = params.iter().map(|p| p.value).collect();
        Ok(Model { structure, params: params.into(), values, motions: motions.into() })
    }

    /// A model with this one's structure and the given parameters (values and free flags).
    fn derive(&self, params: Vec<Parameter>) -> Model {
        let values = params.iter().map(|p| p.value).collect();
        Model {
            structure: Arc::clone(&self.structure),
            params: params.into(),
            values,
            motions: Arc::clone(&self.motions),
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.structure.name
    }

    /// Number of joints (length of a joint vector).
    pub fn n_joints(&self) -> usize {
        self.structure.joints.len()
    }

    /// Number of parameters (free and fixed).
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// The joints, in chain order.
    pub fn joints(&self) -> &[Joint] {
        &self.structure.joints
    }

    /// The segments (base, links, tool) in chain order.
    pub fn segments(&self) -> &[Segment] {
        &self.structure.segments
    }

    /// All parameters in chain order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }

    /// Current values of all parameters: the parameter vector of the model's own geometry.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// This model with all parameter values replaced (SI); rejects a wrong length and
    /// non-finite values. The model is immutable (see [`Model`]), so a new vector makes a new model.
    pub fn with_values(&self, values: &[f64]) -> Result<Model> {
        if values.len() != self.params.len() {
            return Err(Error::Data(format!(
                "{} parameter values given, the model has {}",
                values.len(),
                self.params.len()
            )));
        }
        let mut params = self.params.to_vec();
        for (p, &v) in params.iter_mut().zip(values) {
            p.value = crate::error::finite(|| format!("parameter `{}`", p.name), v)?;
        }
        Ok(self.derive(params))
    }

    /// Index of the parameter called `name`.
    pub fn param_index(&self, name: &str) -> Result<usize> {
        self.params.iter().position(|p| p.name == name).ok_or_else(|| Error::UnknownParameter(name.into()))
    }

    /// Value of the parameter called `name`.
    pub fn value(&self, name: &str) -> Result<f64> {
        Ok(self.values[self.param_index(name)?])
    }

    /// This model with the parameter called `name` set to `value` (SI).
    pub fn with_value(&self, name: &str, value: f64) -> Result<Model> {
        let i = self.param_index(name)?;
        let mut params = self.params.to_vec();
        params[i].value = crate::error::finite(|| format!("parameter `{name}`"), value)?;
        Ok(self.derive(params))
    }

    /// Indices of the parameters matching any of `patterns` (`*` wildcards). A pattern that
    /// matches nothing is an error, so typos do not silently select nothing.
    pub fn select(&self, patterns: &[&str]) -> Result<Vec<usize>> {
        let mut out = vec![];
        // Whether each parameter is chosen already (`out.contains` was quadratic in the matches).
        let mut chosen = vec![false; self.params.len()];
        for pat in patterns {
            let before = out.len();
            for (i, p) in self.params.iter().enumerate() {
                if !chosen[i] && matches_pattern(pat, &p.name) {
                    chosen[i] = true;
                    out.push(i);
                }
            }
            if out.len() == before && !self.params.iter().any(|p| matches_pattern(pat, &p.name)) {
                return Err(Error::UnknownParameter(pat.to_string()));
            }
        }
        out.sort_unstable();
        Ok(out)
    }

    /// This model with the parameters matching `patterns` marked free (`true`) or fixed
    /// (`false`), the others as they are.
    pub fn with_free(&self, patterns: &[&str], free: bool) -> Result<Model> {
        let mut params = self.params.to_vec();
        for i in self.select(patterns)? {
            params[i].free = free;
        }
        Ok(self.derive(params))
    }

    /// This model with exactly the parameters matching `patterns` free.
    pub fn with_free_only(&self, patterns: &[&str]) -> Result<Model> {
        let mut params = self.params.to_vec();
        params.iter_mut().for_each(|p| p.free = false);
        for i in self.select(patterns)? {
            params[i].free = true;
        }
        Ok(self.derive(params))
    }

    /// Indices of the free parameters, in chain order.
    pub fn free_indices(&self) -> Vec<usize> {
        (0..self.params.len()).filter(|&i| self.params[i].free).collect()
    }

    /// Indices of the joint offsets: the parameters each joint reading adds to (`θ` of a
    /// revolute DH/Hayati link, `d` of a prismatic DH link, `offset` of a frame link).
    pub fn joint_offset_indices(&self) -> Vec<usize> {
        (0..self.motions.len()).filter(|&k| self.motions[k].joint.is_some()).collect()
    }

    /// Rejects a joint vector of the wrong length or with non-finite values.
    pub fn check_joints(&self, index: usize, q: &[f64]) -> Result<()> {
        if q.len() != self.structure.joints.len() {
            return Err(Error::JointCount { index, expected: self.structure.joints.len(), got: q.len() });
        }
        for (j, &v) in q.iter().enumerate() {
            crate::error::finite(|| format!("joint `{}` of joint vector {index}", self.structure.joints[j].name), v)?;
        }
        Ok(())
    }

    /// Whether `q` lies within the joint limits.
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.structure.joints.len()
            && q.iter().zip(&self.structure.joints).all(|(&v, j)| v >= j.limits.0 && v <= j.limits.1)
    }

    /// The segment that owns parameter `index`.
    pub fn segment_of(&self, index: usize) -> &Segment {
        self.structure
            .segments
            .iter()
            .find(|s| s.params.contains(&index))
            .expect("every parameter belongs to a segment")
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::{Model, PumaOptions, puma560};

    fn shares_structure(a: &Model, b: &Model) -> bool {
        Arc::ptr_eq(&a.structure, &b.structure) && Arc::ptr_eq(&a.motions, &b.motions)
    }

    /// A clone copies no names, links or joints; a derived model keeps the structure too, so a
    /// workspace compiled for the original recognises it.
    #[test]
    fn clones_and_derived_models_share_the_structure() {
        let model = puma560(PumaOptions::default()).unwrap();
        let clone = model.clone();
        assert!(shares_structure(&model, &clone) && Arc::ptr_eq(&model.params, &clone.params));
        let mut v = model.values().to_vec();
        v[3] += 0.01;
        for derived in [
            model.with_values(&v).unwrap(),
            model.with_value("link3.d", 0.2).unwrap(),
            model.with_free(&["tool.*"], true).unwrap(),
            model.with_free_only(&["base.*"]).unwrap(),
        ] {
            assert!(shares_structure(&model, &derived));
        }
    }

    /// The derived model carries the change in both the vector and the parameter list; the
    /// original keeps its own.
    #[test]
    fn derived_models_change_only_what_they_say() {
        let model = puma560(PumaOptions::default()).unwrap();
        let i = model.param_index("link3.d").unwrap();
        let moved = model.with_value("link3.d", 0.2).unwrap();
        assert_eq!((moved.values()[i], moved.parameters()[i].value), (0.2, 0.2));
        assert_ne!(model.values()[i], 0.2);
        let others =
            |m: &Model| m.values().iter().enumerate().filter(|&(k, _)| k != i).map(|(_, v)| *v).collect::<Vec<_>>();
        assert_eq!(others(&moved), others(&model));
        assert_eq!(moved.free_indices(), model.free_indices());

        let base = model.with_free_only(&["base.*"]).unwrap();
        assert_eq!(base.free_indices(), model.select(&["base.*"]).unwrap());
        assert_eq!(base.values(), model.values());
        let both = base.with_free(&["tool.x"], true).unwrap();
        assert_eq!(both.free_indices(), model.select(&["base.*", "tool.x"]).unwrap());
        assert_eq!(both.with_free(&["tool.x"], false).unwrap(), base);
    }

    /// One model is read by many threads (rayon sweeps, the Python layer) without a lock.
    #[test]
    fn a_model_is_shared_across_threads() {
        fn send_sync<T: Send + Sync>() {}
        send_sync::<Model>();
    }
}
