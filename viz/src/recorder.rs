//! [`EpisodeRecorder`]: one episode written to a Rerun sink, entity by entity.

use std::path::Path;

use copre_robot::Chain;
use copre_robot::math::{Isometry3, Vector3};

use crate::rr::{
    Arrows3D, Boxes3D, Color, FillMode, LineStrips3D, Points3D, RecordingStream,
    RecordingStreamBuilder, Scalars, SeriesLines, TextLog, TextLogLevel, Transform3D,
    ViewCoordinates,
};
use crate::shapes::{ObjectShape, log_shape, object_shape_of};
use crate::{Error, Result, default_blueprint, paths, probability_color, rank_color};

/// One belief cell to draw: its centre (world, m) and obstruction probability.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeliefCell {
    /// Cell centre, world frame, m.
    pub center_m: Vector3,
    /// Probability that the cell is obstructed, in (0, 1).
    pub probability: f64,
}

/// One planner candidate to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateMark {
    /// The candidate's id.
    pub id: usize,
    /// Where the held object would go, world frame.
    pub world_from_target: Isometry3,
    /// The ranking score (higher is better).
    pub score: f64,
    /// Position in the ranking, 0 = best.
    pub rank: usize,
}

/// Writes an episode to a Rerun recording stream under the entity paths of [`paths`], on the
/// [`paths::TIME_SECS`] and [`paths::SAMPLE`] timelines. The layout ([`default_blueprint`]) is
/// sent when the recorder is opened.
pub struct EpisodeRecorder {
    rec: RecordingStream,
    /// For a file: the temporary `.NAME.pPID.RANDOM.partial` the stream writes (removed if the
    /// recorder is dropped unfinished, and by an interrupt handler through the guard), and the
    /// destination [`EpisodeRecorder::finish`] renames it to.
    file: Option<StagedFile>,
    /// `world/arm/<link>` of each moving body, base to tip.
    link_paths: Vec<String>,
    /// Objects whose shape was already logged.
    objects_seen: Vec<String>,
    ee_path: Vec<[f32; 3]>,
    contacts: Vec<([f32; 3], [f32; 3])>,
}

/// A recording file being written under a temporary name.
#[derive(Debug)]
struct StagedFile {
    tmp: tempfile::TempPath,
    dest: std::path::PathBuf,
    _guard: copre_robot::staging::Staged,
}

fn arr(v: &Vector3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn transform_of(iso: &Isometry3) -> Transform3D {
    let q = iso.rotation.quaternion();
    Transform3D::from_translation_rotation(
        arr(&iso.translation.vector),
        crate::rr::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

fn check_finite(what: &'static str, values: impl IntoIterator<Item = f64>) -> Result<()> {
    if values.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(Error::NotFinite { what })
    }
}

fn check_pose(what: &'static str, iso: &Isometry3) -> Result<()> {
    let q = iso.rotation.quaternion();
    check_finite(
        what,
        iso.translation
            .vector
            .iter()
            .copied()
            .chain(q.coords.iter().copied()),
    )
}

/// Entity-path-safe name: letters, digits, `_` and `-` kept, anything else becomes `_`.
fn entity_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "_".to_owned() } else { s }
}

impl EpisodeRecorder {
    /// A recorder writing to the `.rrd` file at `path` (created or replaced).
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be created; [`Error::Rerun`] otherwise.
    pub fn to_file(application_id: &'static str, path: &Path) -> Result<Self> {
        let file_error = |message: String| Error::File {
            path: path.to_owned(),
            message,
        };
        copre_robot::output::check_output_file(path, &[]).map_err(file_error)?;
        let tmp = copre_robot::output::temp_beside(path)
            .map_err(|e| file_error(e.to_string()))?
            .into_temp_path();
        let guard = copre_robot::staging::Staged::new(&tmp);
        let rec = RecordingStreamBuilder::new(application_id)
            .save(&tmp)
            .map_err(|e| file_error(e.to_string()))?;
        let mut me = Self::from_stream(rec)?;
        me.file = Some(StagedFile {
            tmp,
            dest: path.to_owned(),
            _guard: guard,
        });
        Ok(me)
    }

    /// A recorder writing to memory, and the storage to read the messages back from.
    ///
    /// # Errors
    /// [`Error::Rerun`] when the SDK cannot open the sink.
    pub fn in_memory(
        application_id: &'static str,
    ) -> Result<(Self, crate::rr::sink::MemorySinkStorage)> {
        let (rec, storage) = RecordingStreamBuilder::new(application_id).memory()?;
        Ok((Self::from_stream(rec)?, storage))
    }

    /// A recorder on an open stream: logs the world's axes (z up), the series styles and the
    /// blueprint.
    ///
    /// # Errors
    /// [`Error::Rerun`] when logging fails.
    pub fn from_stream(rec: RecordingStream) -> Result<Self> {
        default_blueprint().send(&rec, crate::rr::blueprint::BlueprintActivation::default())?;
        rec.log_static(paths::WORLD, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        rec.log_static(
            paths::DETECTOR_SCORE,
            &SeriesLines::new()
                .with_names(["score / γ"])
                .with_colors([Color::from_rgb(30, 110, 220)]),
        )?;
        rec.log_static(
            paths::DETECTOR_THRESHOLD,
            &SeriesLines::new()
                .with_names(["threshold"])
                .with_colors([Color::from_rgb(220, 40, 40)]),
        )?;
        Ok(Self {
            rec,
            file: None,
            link_paths: Vec::new(),
            objects_seen: Vec::new(),
            ee_path: Vec::new(),
            contacts: Vec::new(),
        })
    }

    /// The underlying stream (to log anything else).
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Sets the time of what follows: `t_secs` on [`paths::TIME_SECS`] and `sample` on
    /// [`paths::SAMPLE`].
    pub fn set_time(&self, t_secs: f64, sample: i64) {
        self.rec
            .set_duration_secs(paths::TIME_SECS, t_secs.max(0.0));
        self.rec.set_time_sequence(paths::SAMPLE, sample);
    }

    /// Logs the arm's collision shapes once, as static children of each body's entity
    /// (`world/arm/<base>` and `world/arm/<link>`); mesh shapes are skipped. Returns how many
    /// shapes were drawn.
    ///
    /// # Errors
    /// [`Error::Rerun`] when logging fails.
    pub fn log_arm_geometry(&mut self, chain: &Chain) -> Result<usize> {
        let color = Color::from_rgb(170, 175, 185);
        let mut drawn = 0;
        let base_path = format!("{}/{}", paths::ARM, entity_name(chain.base().name()));
        self.rec
            .log_static(base_path.as_str(), &Transform3D::IDENTITY)?;
        let mut bodies = vec![(base_path, chain.base())];
        self.link_paths.clear();
        for link in chain.links() {
            let path = format!("{}/{}", paths::ARM, entity_name(link.name()));
            self.link_paths.push(path.clone());
            bodies.push((path, link));
        }
        for (path, link) in bodies {
            for (k, shape) in link.collisions().iter().enumerate() {
                let Some(drawable) = object_shape_of(&shape.geometry) else {
                    continue;
                };
                let shape_path = format!("{path}/collision_{k}");
                self.rec
                    .log_static(shape_path.as_str(), &transform_of(&shape.body_from_shape))?;
                log_shape(&self.rec, &shape_path, &drawable, color, true)?;
                drawn += 1;
            }
        }
        Ok(drawn)
    }

    /// Logs the arm's body poses at joint positions `q_rad` (forward kinematics of `chain`,
    /// whose base frame is the world frame), and appends the tip to the end-effector path
    /// ([`EpisodeRecorder::log_ee_point`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong-length `q_rad`; [`Error::NotFinite`];
    /// [`Error::Rerun`].
    pub fn log_arm_pose(&mut self, chain: &Chain, q_rad: &[f64]) -> Result<()> {
        if q_rad.len() != chain.dof() {
            return Err(Error::DimensionMismatch {
                what: "q_rad",
                expected: chain.dof(),
                got: q_rad.len(),
            });
        }
        check_finite("q_rad", q_rad.iter().copied())?;
        if self.link_paths.len() != chain.dof() {
            self.log_arm_geometry(chain)?;
        }
        for (path, pose) in self.link_paths.iter().zip(chain.link_poses(q_rad)) {
            self.rec.log(path.as_str(), &transform_of(&pose))?;
        }
        let tip = chain.tool_pose(q_rad);
        self.log_ee_point(&tip.translation.vector)
    }

    /// Appends a point to the end-effector path (drawn by [`EpisodeRecorder::log_ee_path`]).
    ///
    /// # Errors
    /// [`Error::NotFinite`].
    pub fn log_ee_point(&mut self, p_in_world_m: &Vector3) -> Result<()> {
        check_finite("end-effector point", p_in_world_m.iter().copied())?;
        self.ee_path.push(arr(p_in_world_m));
        Ok(())
    }

    /// Logs the end-effector path so far as one line strip (call it every few samples: each
    /// call writes the whole strip).
    ///
    /// # Errors
    /// [`Error::Rerun`].
    pub fn log_ee_path(&self) -> Result<()> {
        self.rec.log(
            paths::EE_PATH,
            &LineStrips3D::new([self.ee_path.clone()])
                .with_radii([0.0015])
                .with_colors([Color::from_rgb(250, 160, 30)]),
        )?;
        Ok(())
    }

    /// Logs a scene object's pose at `world/objects/<name>`; its shape is logged (static) the
    /// first time the name is seen.
    ///
    /// # Errors
    /// [`Error::NotFinite`]; [`Error::Rerun`].
    pub fn log_object(
        &mut self,
        name: &str,
        shape: &ObjectShape,
        world_from_object: &Isometry3,
        color: [u8; 3],
    ) -> Result<()> {
        check_pose("object pose", world_from_object)?;
        let path = format!("{}/{}", paths::OBJECTS, entity_name(name));
        if !self.objects_seen.iter().any(|n| n == &path) {
            log_shape(
                &self.rec,
                &format!("{path}/shape"),
                shape,
                Color::from_rgb(color[0], color[1], color[2]),
                true,
            )?;
            self.objects_seen.push(path.clone());
        }
        self.rec
            .log(path.as_str(), &transform_of(world_from_object))?;
        Ok(())
    }

    /// Logs the belief cells (those the caller chose to show, e.g. above a probability floor) as
    /// boxes of edge `resolution_m`, coloured by probability ([`probability_color`]). An empty
    /// slice clears the drawing.
    ///
    /// # Errors
    /// [`Error::NotFinite`]; [`Error::Rerun`].
    pub fn log_belief(&self, resolution_m: f64, cells: &[BeliefCell]) -> Result<()> {
        check_finite("resolution_m", [resolution_m])?;
        let h = (0.5 * resolution_m) as f32;
        let mut centers = Vec::with_capacity(cells.len());
        for c in cells {
            check_finite(
                "belief cell",
                c.center_m.iter().copied().chain([c.probability]),
            )?;
            centers.push(arr(&c.center_m));
        }
        self.rec.log(
            paths::BELIEF,
            &Boxes3D::from_centers_and_half_sizes(
                centers,
                std::iter::repeat_n([h, h, h], cells.len()),
            )
            .with_colors(cells.iter().map(|c| probability_color(c.probability)))
            .with_fill_mode(FillMode::Solid),
        )?;
        Ok(())
    }

    /// Logs the planner's candidates as points labelled `#id score`, coloured by rank.
    ///
    /// # Errors
    /// [`Error::NotFinite`]; [`Error::Rerun`].
    pub fn log_candidates(&self, candidates: &[CandidateMark]) -> Result<()> {
        let n = candidates.len();
        let mut points = Vec::with_capacity(n);
        for c in candidates {
            check_pose("candidate pose", &c.world_from_target)?;
            points.push(arr(&c.world_from_target.translation.vector));
        }
        self.rec.log(
            paths::CANDIDATES,
            &Points3D::new(points)
                .with_radii([0.004])
                .with_colors(candidates.iter().map(|c| rank_color(c.rank, n)))
                .with_labels(
                    candidates
                        .iter()
                        .map(|c| format!("#{} {:+.2}", c.id, c.score)),
                ),
        )?;
        Ok(())
    }

    /// Logs a confirmed contact at `p_in_world_m` with the estimated force on the robot
    /// `f_hat_world_n` (N, drawn at 1 cm per newton), adding it to the episode's contacts, and
    /// an event line.
    ///
    /// # Errors
    /// [`Error::NotFinite`]; [`Error::Rerun`].
    pub fn log_contact(
        &mut self,
        p_in_world_m: &Vector3,
        f_hat_world_n: Option<&Vector3>,
        text: &str,
    ) -> Result<()> {
        check_finite("contact point", p_in_world_m.iter().copied())?;
        let f = match f_hat_world_n {
            Some(f) => {
                check_finite("f_hat", f.iter().copied())?;
                arr(&(f * 0.01))
            }
            None => [0.0; 3],
        };
        self.contacts.push((arr(p_in_world_m), f));
        let red = Color::from_rgb(230, 30, 30);
        self.rec.log(
            paths::CONTACTS,
            &Points3D::new(self.contacts.iter().map(|c| c.0))
                .with_radii([0.006])
                .with_colors([red]),
        )?;
        self.rec.log(
            paths::CONTACT_FORCES,
            &Arrows3D::from_vectors(self.contacts.iter().map(|c| c.1))
                .with_origins(self.contacts.iter().map(|c| c.0))
                .with_colors([red]),
        )?;
        self.log_event(text, TextLogLevel::WARN)
    }

    /// Logs the detector's normalised score (score / γ; `None` while warming up logs nothing)
    /// and the threshold 1.
    ///
    /// # Errors
    /// [`Error::Rerun`].
    pub fn log_detector(&self, normalized_score: Option<f64>) -> Result<()> {
        if let Some(s) = normalized_score.filter(|s| s.is_finite()) {
            self.rec.log(paths::DETECTOR_SCORE, &Scalars::single(s))?;
            self.rec
                .log(paths::DETECTOR_THRESHOLD, &Scalars::single(1.0))?;
        }
        Ok(())
    }

    /// Logs one value of the arm's signal `name` (a path under `/signals`, e.g.
    /// `tau_nm/joint2` or `driver/missed_deadlines`). Non-finite values are logged as they are:
    /// a broken signal is what the plot must show.
    ///
    /// # Errors
    /// [`Error::Rerun`].
    pub fn log_signal(&self, name: &str, value: f64) -> Result<()> {
        self.rec.log(
            format!("{}/{name}", paths::SIGNALS),
            &Scalars::single(value),
        )?;
        Ok(())
    }

    fn log_event(&self, text: &str, level: &str) -> Result<()> {
        self.rec
            .log(paths::EVENTS, &TextLog::new(text).with_level(level))?;
        Ok(())
    }

    /// Logs an informational event line.
    ///
    /// # Errors
    /// [`Error::Rerun`].
    pub fn log_info(&self, text: &str) -> Result<()> {
        self.log_event(text, TextLogLevel::INFO)
    }

    /// Logs a warning event line (a contact, a failure).
    ///
    /// # Errors
    /// [`Error::Rerun`].
    pub fn log_warning(&self, text: &str) -> Result<()> {
        self.log_event(text, TextLogLevel::WARN)
    }

    /// Flushes everything to the sink and waits for it.
    ///
    /// # Errors
    /// [`Error::Rerun`] when the sink fails to flush.
    pub fn finish(&mut self) -> Result<()> {
        let dest = self.file.as_ref().map(|f| f.dest.clone());
        self.rec.flush_blocking().map_err(|e| Error::File {
            path: dest.clone().unwrap_or_else(|| "<rerun sink>".into()),
            message: e.to_string(),
        })?;
        if let Some(f) = self.file.take() {
            f.tmp.persist(&f.dest).map_err(|e| Error::File {
                path: f.dest.clone(),
                message: format!("renaming the finished recording into place: {}", e.error),
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entity_names_are_sanitised() {
        assert_eq!(entity_name("link 1/a"), "link_1_a");
        assert_eq!(entity_name(""), "_");
        assert_eq!(entity_name("eef_link-2"), "eef_link-2");
    }
}
