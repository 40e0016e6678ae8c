//! The loop's errors: a failure of something it drives, never a failed task (a task that does not
//! succeed ends in a [`copre_planner::State::Failed`] state, which is a result).

/// What stops an episode before its task ends.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The arm failed: disconnected, faulted, or it refused a command.
    #[error("the arm failed")]
    Arm(#[from] copre_robot::Error),
    /// A motion could not be turned into joint commands.
    #[error("the motion could not be commanded")]
    Motion(#[from] copre_motion::Error),
    /// The contact detector failed.
    #[error("the detector failed")]
    Detector(#[from] copre_detector::Error),
    /// The belief refused an update or a query.
    #[error("the belief refused an update")]
    Belief(#[from] copre_belief::Error),
    /// The planner refused an input or a transition.
    #[error("the planner refused an input")]
    Planner(#[from] copre_planner::Error),
    /// The task's geometry or settings are unusable.
    #[error("the task: {field} {problem}")]
    InvalidTask {
        /// The setting.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// The observer (recording, display) failed.
    #[error("the recording failed")]
    Observer(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// Results of the loop.
pub type Result<T, E = Error> = std::result::Result<T, E>;
