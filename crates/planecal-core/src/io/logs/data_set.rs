//! A data set assembled from a planes file and touch and point logs, every row with its origin.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::{PointLog, TouchLog, open_log, stream_points, stream_touches};
use crate::error::{Error, Result};
use crate::io::conventions::Conventions;
use crate::io::planes::PlanesFile;
use crate::io::{input_err, load_planes_file};
use crate::measure::{DataSet, Plane, PlaneEntry};
use crate::model::Model;
// ---------------------------------------------------------------------------------------------
// Assembling a data set.

/// Where a touch or point of a [`LoadedData`] came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowOrigin {
    /// Index into [`LoadedData::files`].
    pub file: usize,
    /// 1-based line.
    pub line: usize,
    /// The touch log's `pose` field (None for points and for logs without the column).
    pub pose: Option<String>,
}

/// A data set assembled from logs, with the notes for the user and each row's origin.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedData {
    /// The measurements, SI.
    pub data: DataSet,
    /// Remarks (ignored columns, guessed planes, untouched planes, …).
    pub notes: Vec<String>,
    /// The log files, in the order given.
    pub files: Vec<PathBuf>,
    /// Origin of each touch (data-set order).
    pub touch_origins: Vec<RowOrigin>,
    /// Origin of each point measurement (data-set order).
    pub point_origins: Vec<RowOrigin>,
}

impl LoadedData {
    /// `file:line` of touch `i`.
    pub fn touch_source(&self, i: usize) -> String {
        let o = &self.touch_origins[i];
        format!("{}:{}", self.files[o.file].display(), o.line)
    }

    /// `file:line` of point measurement `i`.
    pub fn point_source(&self, i: usize) -> String {
        let o = &self.point_origins[i];
        format!("{}:{}", self.files[o.file].display(), o.line)
    }
}

/// Builds a [`LoadedData`] one row at a time, so a log streams into the data set without an
/// intermediate list. Planes without geometry get their initial guess in [`Assembler::finish`],
/// once all their touches are in.
struct Assembler<'m> {
    model: &'m Model,
    planes: PlanesFile,
    touch_logs: usize,
    out: LoadedData,
}

impl<'m> Assembler<'m> {
    fn new(model: &'m Model, planes: Option<&PlanesFile>) -> Self {
        let planes = planes.cloned().unwrap_or_default();
        // Stands in for a plane whose guess is fitted through its touches at the end.
        let pending = Plane::from_height_and_tilts(0.0, 0.0, 0.0);
        let entries = planes
            .planes
            .iter()
            .map(|s| PlaneEntry { name: s.name.clone(), plane: s.plane.unwrap_or(pending), estimated: s.estimated })
            .collect();
        let data = DataSet::new(model.n_joints(), entries);
        let out = LoadedData { data, notes: vec![], files: vec![], touch_origins: vec![], point_origins: vec![] };
        Assembler { model, planes, touch_logs: 0, out }
    }

    /// Registers a log file; returns its index for the rows' origins.
    fn file(&mut self, path: &Path) -> usize {
        self.out.files.push(path.to_path_buf());
        self.out.files.len() - 1
    }

    fn touch(&mut self, file: usize, plane: usize, q: &[f64], line: usize, pose: Option<&str>) -> Result<()> {
        self.out.data.add_touch(plane, q).map_err(|e| input_err(&self.out.files[file], line, "row", e.to_string()))?;
        self.out.touch_origins.push(RowOrigin { file, line, pose: pose.map(str::to_string) });
        Ok(())
    }

    fn point(&mut self, file: usize, q: &[f64], point: Vector3<f64>, line: usize) -> Result<()> {
        self.out.data.add_point(q, point).map_err(|e| input_err(&self.out.files[file], line, "row", e.to_string()))?;
        self.out.point_origins.push(RowOrigin { file, line, pose: None });
        Ok(())
    }

    /// Tool points (with the model as loaded) of the touches on plane `s`.
    fn tips_on(&self, s: usize) -> Result<Vec<Vector3<f64>>> {
        let data = &self.out.data;
        (0..data.n_touches())
            .filter(|&i| data.touch(i).0 == s)
            .map(|i| Ok(crate::kinematics::tool_pose(self.model, self.model.values(), data.touch(i).1)?.translation))
            .collect()
    }

    /// Guesses the first face of each gauge block given without a pose, and checks that a
    /// given first face points out of its block; returns which planes are done.
    fn gauge_faces(&mut self, entries: &mut [PlaneEntry]) -> Result<Vec<bool>> {
        let mut done = vec![false; entries.len()];
        for g in &self.planes.gauges {
            let [a, b] = g.faces;
            let tips = [self.tips_on(a)?, self.tips_on(b)?];
            match self.planes.planes[a].plane {
                None => {
                    let (p, rms) = crate::io::planes::gauge::guess_first_face(&tips, g.separation).ok_or_else(|| {
                        input_err(
                            &self.planes.path,
                            g.line,
                            format!("gauge[{}]", g.name),
                            format!(
                                "no pose given and none can be fitted: {} and {} touch(es) on its faces, three not collinear on one face needed; give `normal` + `offset`",
                                tips[0].len(),
                                tips[1].len()
                            ),
                        )
                    })?;
                    self.out.notes.push(format!(
                        "gauge block `{}`: initial pose fitted through the touches of its faces with the model as loaded (RMS distance {:.3} mm)",
                        g.name,
                        rms * 1e3
                    ));
                    entries[a].plane = p;
                }
                Some(p) => {
                    if let Some(reason) = crate::io::planes::gauge::check_orientation(&p, &tips[1], g.separation) {
                        return Err(input_err(&self.planes.path, g.line, format!("gauge[{}].normal", g.name), reason));
                    }
                }
            }
            done[a] = true;
            done[b] = true;
        }
        Ok(done)
    }

    fn finish(mut self) -> Result<LoadedData> {
        let mut entries = self.out.data.planes().to_vec();
        let done = self.gauge_faces(&mut entries)?;
        let counts = self.out.data.touches_per_plane();
        for (s, spec) in self.planes.planes.iter().enumerate() {
            if spec.plane.is_none() && !done[s] {
                let tips = self.tips_on(s)?;
                let (p, rms) = Plane::fit(&tips).map_err(|e| {
                    let reason = match e {
                        Error::Plane { reason, .. } => reason,
                        other => other.to_string(),
                    };
                    input_err(
                        &self.planes.path,
                        spec.line,
                        format!("plane[{}]", spec.name),
                        format!("no initial guess given and none can be fitted through its {} touch(es): {reason}; give `normal` + `offset`", tips.len()),
                    )
                })?;
                self.out.notes.push(format!(
                    "plane `{}`: initial guess fitted through its {} touches with the model as loaded (RMS distance {:.3} mm)",
                    spec.name,
                    tips.len(),
                    rms * 1e3
                ));
                entries[s].plane = p;
            }
            if counts[s] == 0 && self.touch_logs > 0 {
                self.out.notes.push(format!("plane `{}` has no touches in the logs", spec.name));
            }
        }
        self.out.data.set_planes(entries)?;
        for g in &self.planes.gauges {
            self.out
                .data
                .add_gauge(g.block())
                .map_err(|e| crate::io::planes::gauge::at_gauge(&self.planes.path, g, e))?;
        }
        Ok(self.out)
    }
}

/// Builds a [`DataSet`] for `model` from a planes file and parsed logs. Estimated planes without
/// geometry get the least-squares plane through their touches (computed with `model`).
pub fn assemble(
    model: &Model,
    planes: Option<&PlanesFile>,
    touches: &[TouchLog],
    points: &[PointLog],
) -> Result<LoadedData> {
    let mut asm = Assembler::new(model, planes);
    asm.touch_logs = touches.len();
    for log in touches {
        asm.out.notes.extend(log.notes.iter().cloned());
        let file = asm.file(&log.path);
        for t in &log.touches {
            asm.touch(file, t.plane, &t.q, t.line, t.pose.as_deref())?;
        }
    }
    for log in points {
        asm.out.notes.extend(log.notes.iter().cloned());
        let file = asm.file(&log.path);
        for p in &log.points {
            asm.point(file, &p.q, p.point, p.line)?;
        }
    }
    asm.finish()
}

/// Reads the planes file and the logs and assembles the data set: the one call a front end needs.
/// The logs stream into the data set row by row (memory: the data set, not the files).
///
/// # Example
///
/// ```
/// use planecal_core::{load_data, scara_rrp};
/// # fn main() -> planecal_core::Result<()> {
/// let dir = std::env::temp_dir().join(format!("planecal-doc-load-data-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let planes = dir.join("planes.toml");
/// std::fs::write(&planes, "units = { length = \"mm\" }\n[[plane]]\nname = \"table\"\nnormal = [0, 0, 1]\noffset = -120\n").unwrap();
/// let touches = dir.join("touches.csv");
/// std::fs::write(&touches, "# units: angle=deg, length=mm\nplane,link1,link2,link3\ntable,10,20,30\ntable,-15,40,35\n").unwrap();
///
/// let loaded = load_data(&scara_rrp()?, Some(&planes), &[touches], &[])?;
/// assert_eq!(loaded.data.n_touches(), 2);
/// // Read in SI: the prismatic joint's 30 mm is 0.03 m, the first angle 10° in radians.
/// let (plane, q) = loaded.data.touch(0);
/// assert_eq!(plane, 0);
/// assert!((q[2] - 0.03).abs() < 1e-15 && (q[0] - 10f64.to_radians()).abs() < 1e-15);
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok(())
/// # }
/// ```
pub fn load_data(
    model: &Model,
    planes: Option<&Path>,
    touch_logs: &[PathBuf],
    point_logs: &[PathBuf],
) -> Result<LoadedData> {
    load_data_with_conventions(model, planes, touch_logs, point_logs, None)
}

/// [`load_data`] with the user's joint conventions applied to every reading as it is read,
/// before it enters the data set (see [`super::conventions`]).
pub fn load_data_with_conventions(
    model: &Model,
    planes: Option<&Path>,
    touch_logs: &[PathBuf],
    point_logs: &[PathBuf],
    conventions: Option<&Conventions>,
) -> Result<LoadedData> {
    let planes = planes.map(load_planes_file).transpose()?;
    let mut asm = Assembler::new(model, planes.as_ref());
    asm.touch_logs = touch_logs.len();
    for path in touch_logs {
        let file = asm.file(path);
        let (notes, _) =
            stream_touches(open_log(path)?, path, model, planes.as_ref(), conventions, |plane, q, line, pose| {
                asm.touch(file, plane, q, line, pose)
            })?;
        asm.out.notes.extend(notes);
    }
    for path in point_logs {
        let file = asm.file(path);
        let (notes, _) =
            stream_points(open_log(path)?, path, model, conventions, |q, p, line| asm.point(file, q, p, line))?;
        asm.out.notes.extend(notes);
    }
    asm.finish()
}
