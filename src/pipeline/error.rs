//! Why the pipeline refused a request, with the class of failure the command line turns into its
//! exit code.

use super::area::AreaError;
use super::cost_grid::CostGridError;
use super::endpoints::NotFree;
use super::request::Place;
use crate::airspace::OutsideBy;
use crate::geo::{LatLonAlt, LatLonBox};
use crate::grid::Voxel;
use crate::mission::build::MissionError;
use crate::mission::check::{ViolationKind, Violations};
use crate::planner::{Endpoint, Moves, PlanError};
use crate::render::RenderError;
use crate::risk::{RestrictError, RiskCategory};
use std::fmt;
use thiserror::Error;

/// The class of a failure (the command line's exit codes 2, 3, 4 and 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a value, a file, a request that cannot be planned as given.
    BadInput,
    /// No plan: the start or goal is blocked, or the goal is unreachable.
    NoPlan,
    /// Safety refusal: the mission would break the ceiling, a fence or an obstacle.
    Safety,
    /// A bug (a picture or a file that could not be rendered).
    Internal,
}

/// Where an endpoint of a failed plan is on Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndpointLocation {
    /// Start or goal.
    pub which: Endpoint,
    /// The voxel.
    pub voxel: Voxel,
    /// Its centroid.
    pub position: LatLonAlt,
}

impl fmt::Display for EndpointLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.position;
        write!(
            f,
            "{} {} at lat {:.6}, lon {:.6}, {:.0} m AMSL",
            self.which, self.voxel, p.lat_deg, p.lon_deg, p.alt_m
        )
    }
}

/// A pipeline failure. Its message is one line; the variants that wrap a lower error as a
/// `#[source]` print only their context, the others carry the lower error inside their message
/// (a source would be printed twice by `{:#}` chains). [`PipelineError::reason`] gives the whole
/// chain on one line.
#[derive(Debug, Error)]
pub enum PipelineError {
    /// An endpoint outside the grid.
    #[error("{which} ({}, {}, {}) is outside the grid (0..{nx}, 0..{ny}, 0..{nz})", at[0], at[1], at[2])]
    OutsideGrid {
        /// Start or goal.
        which: Endpoint,
        /// The indices given.
        at: [i64; 3],
        /// Cells east.
        nx: usize,
        /// Cells north.
        ny: usize,
        /// Layers.
        nz: usize,
    },
    /// No endpoint given and the map has no default route.
    #[error("no {which} given and the map records no default route: name both endpoints")]
    NoDefaultRoute {
        /// Start or goal.
        which: Endpoint,
    },
    /// A saved map folder was refused.
    #[error(transparent)]
    SavedMap(#[from] super::saved_map::SavedMapError),
    /// A LAT,LON endpoint outside the grid rectangle.
    #[error("{which} {place} is {by} of the grid (grid spans {span})")]
    PlaceOutsideGrid {
        /// Start or goal.
        which: Endpoint,
        /// The place asked for.
        place: Place,
        /// How far outside, and in which direction.
        by: OutsideBy,
        /// The grid's lat/lon span.
        span: LatLonBox,
    },
    /// A LAT,LON endpoint's layer is not in the grid.
    #[error("{which} layer {layer} does not exist: the grid has layers 0..{nz}")]
    LayerOutside {
        /// Start or goal.
        which: Endpoint,
        /// The layer asked for.
        layer: i64,
        /// Layers.
        nz: usize,
    },
    /// A LAT,LON endpoint on a map with no place on Earth.
    #[error(
        "{which} {place}: a raw cost grid has no place on Earth; give the {which} as a voxel I,J,K"
    )]
    PlaceOnRawGrid {
        /// Start or goal.
        which: Endpoint,
        /// The place asked for.
        place: Place,
    },
    /// The takeoff or landing column is not free down to the ground.
    #[error("{0}")]
    NotFree(Box<NotFree>),
    /// The snap radius is not a number of metres ≥ 0.
    #[error("snap radius {0}: must be a finite number of metres ≥ 0")]
    SnapRadius(f64),
    /// λ is negative or not finite.
    #[error("distance weight {0}: must be a finite number ≥ 0")]
    DistanceWeight(f64),
    /// The acceptance radius is not a positive number of metres.
    #[error("acceptance radius {0}: must be a positive number of metres")]
    AcceptanceRadius(f64),
    /// The item limit cannot hold even the shortest mission.
    #[error("maximum mission items {0}: must be at least 3 (takeoff, a waypoint and the end)")]
    MaxItems(usize),
    /// The line-of-sight per-voxel tolerance is not a C_total ≥ 0.
    #[error("risk tolerance {0}: must be a finite C_total ≥ 0")]
    RiskTolerance(f64),
    /// The allowed risk increase is not a fraction ≥ 0.
    #[error("maximum risk increase {}: must be a finite number of percent ≥ 0", .0 * 100.0)]
    MaxRiskIncrease(f64),
    /// The risk categories cannot be restricted as asked.
    #[error("risk categories {}: {error}", list(categories))]
    Risks {
        /// The categories asked for.
        categories: Vec<RiskCategory>,
        /// Why not.
        error: RestrictError,
    },
    /// A raw cost grid has no risk categories to choose from.
    #[error("a raw cost grid has no risk categories to restrict the cost to")]
    RisksOnRawGrid,
    /// The planner found no path (or refused the query).
    #[error("{error}{}", located(.location))]
    Plan {
        /// The planner's error.
        error: PlanError,
        /// The blocked endpoint on Earth, when the map has a place on Earth.
        location: Option<Box<EndpointLocation>>,
    },
    /// The mission builder refused the path.
    #[error("{}{}", mission_message(.error), eq21_hint(.error, *.moves))]
    Mission {
        /// The builder's refusal.
        error: MissionError,
        /// The move set the path was planned with (an Eq. 21 path may cut an obstacle's corner).
        moves: Moves,
    },
    /// The rendered mission failed the safety check.
    #[error("mission refused: {}", one_line(.0))]
    Refused(Violations),
    /// A picture could not be drawn.
    #[error("rendering {what}")]
    Render {
        /// Which picture.
        what: String,
        /// Why.
        #[source]
        source: RenderError,
    },
    /// A JSON file could not be written.
    #[error("writing {what}")]
    Json {
        /// Which file.
        what: &'static str,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// The map and the geography do not fit together.
    #[error("the risk map's grid {map} does not match the scenario's grid {scenario}")]
    GridMismatch {
        /// The map's nx×ny×nz.
        map: String,
        /// The scenario's nx×ny×nz.
        scenario: String,
    },
    /// A raw cost grid was refused.
    #[error(transparent)]
    CostGrid(#[from] CostGridError),
    /// The mission's flight time cannot be estimated (a mission riskroute built always can: a
    /// bug).
    #[error(transparent)]
    FlightTime(crate::flight::FlightTimeError),
    /// The mission would fly beyond the UAV's endurance less its reserve.
    #[error("mission refused: {error} ({autopilot} model, {uav}); --allow-beyond-endurance writes it anyway")]
    Endurance {
        /// The comparison and the distance to save.
        error: crate::flight::endurance::BeyondEndurance,
        /// Autopilot modelled.
        autopilot: &'static str,
        /// UAV profile name.
        uav: String,
    },
    /// The HTML report could not be built from the plan's own files (a bug).
    #[error("building the HTML report")]
    Report(#[source] crate::report::ReportError),
    /// No grid could be chosen around a route over an extract.
    #[error(transparent)]
    Area(#[from] AreaError),
}

fn list(c: &[RiskCategory]) -> String {
    c.iter().map(|c| c.name()).collect::<Vec<_>>().join(",")
}

fn located(l: &Option<Box<EndpointLocation>>) -> String {
    l.as_ref().map(|l| format!(" ({l})")).unwrap_or_default()
}

/// Violations are one per line in the library; "; " between them on one line.
fn one_line(v: &Violations) -> String {
    v.to_string().replace('\n', "; ")
}

/// After an obstacle refusal of an Eq. 21 path: why, and what to do.
fn eq21_hint(e: &MissionError, moves: Moves) -> &'static str {
    match e {
        MissionError::Refused(v)
            if moves == Moves::Eq21 && v.0.iter().any(|x| x.kind == ViolationKind::Obstacle) =>
        {
            " (planned with --moves eq21, whose diagonals may pass an obstacle's edge or corner: plan with --moves safe)"
        }
        _ => "",
    }
}

fn mission_message(e: &MissionError) -> String {
    match e {
        MissionError::Refused(v) => format!("mission refused: {}", one_line(v)),
        other => other.to_string().replace('\n', " "),
    }
}

impl PipelineError {
    /// The class of the failure.
    pub fn kind(&self) -> ErrorKind {
        match self {
            PipelineError::OutsideGrid { .. }
            | PipelineError::NoDefaultRoute { .. }
            | PipelineError::SavedMap(_)
            | PipelineError::PlaceOutsideGrid { .. }
            | PipelineError::LayerOutside { .. }
            | PipelineError::PlaceOnRawGrid { .. }
            | PipelineError::SnapRadius(_)
            | PipelineError::DistanceWeight(_)
            | PipelineError::AcceptanceRadius(_)
            | PipelineError::MaxItems(_)
            | PipelineError::RiskTolerance(_)
            | PipelineError::MaxRiskIncrease(_)
            | PipelineError::Risks { .. }
            | PipelineError::RisksOnRawGrid
            | PipelineError::GridMismatch { .. }
            | PipelineError::CostGrid(_) => ErrorKind::BadInput,
            PipelineError::NotFree(_) => ErrorKind::NoPlan,
            PipelineError::Area(AreaError::Unstable(_)) => ErrorKind::Internal,
            PipelineError::Area(_) => ErrorKind::BadInput,
            PipelineError::Plan { error, .. } => match error {
                PlanError::StartBlocked { .. }
                | PlanError::GoalBlocked { .. }
                | PlanError::NoPath { .. } => ErrorKind::NoPlan,
                _ => ErrorKind::BadInput,
            },
            PipelineError::Mission { .. }
            | PipelineError::Refused(_)
            | PipelineError::Endurance { .. } => ErrorKind::Safety,
            PipelineError::Render { .. }
            | PipelineError::Json { .. }
            | PipelineError::FlightTime(_)
            | PipelineError::Report(_) => ErrorKind::Internal,
        }
    }

    /// The message with every source after it, on one line (for a batch's summary).
    pub fn reason(&self) -> String {
        crate::error_chain(self).replace('\n', " ")
    }
}
