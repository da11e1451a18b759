//! The gait lab: what a gait laboratory makes of a walk, for every front (the CLI's
//! `gait-report` and `export c3d`, and the page's gait analysis). The walk is recorded
//! sample by sample ([`walk::LabWalk`]), the report assembled from the walks
//! ([`gait_report`]), the markers and force platforms written as C3D ([`gait_lab`], [`c3d`]),
//! and the figures drawn with a small software plotter ([`plot`]): no GPU, no system fonts.

pub mod c3d;
pub mod gait_lab;
pub mod gait_report;
pub mod plot;
pub mod walk;
