//! PNG rendering of risk maps and paths (SPEC §8; the paper's Figs. 9–12), with plotters' bitmap
//! backend and an embedded font (`assets/DejaVuSans.ttf`), so no system font is ever needed.
//!
//! Every function returns PNG bytes; writing files is the caller's job (atomically).
//!
//! One file per concern:
//! - [`top`]: top views ([`render_layer`], [`render_paths`]): cells coloured on a viridis-like
//!   scale ([`colormap::viridis`]) whose range is the finite, non-obstacle values of the **whole**
//!   `values` array (all layers), so the per-layer images of one map share a scale and can be
//!   compared side by side; obstacle voxels in dark grey; building footprints outlined in black;
//!   no-fly zones outlined in red; paths in white (with a black casing) or, for several paths, in
//!   a palette; start (circle, "S") and goal (square, "G") markers. Axes in metres east/north of
//!   the grid's south-west corner, equal scale.
//! - [`colourbar`]: the colour bar and the overlay key beside a top view.
//! - [`profile`]: the side profile of a path ([`render_profile`]).
//! - [`canvas`]: what every picture of the crate shares (also `experiment::plot`): the embedded
//!   font, the pixel buffer → PNG step, the grid and series-key styling of line charts.
//! - [`colormap`]: the colour scale.

pub mod canvas;
pub mod colormap;
pub mod colourbar;
pub mod profile;
pub mod top;

pub use canvas::{png_size, FONT};
pub use profile::render_profile;
pub use top::{
    render_layer, render_layer_in_range, render_paths, value_range, LabelledPath, LayerView,
    NO_FLY_RGB, OBSTACLE_RGB, PATH_PALETTE,
};

use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::{BitMapBackend, DrawingBackend};
use thiserror::Error;

/// The error type of plotters' bitmap backend.
pub type BitmapError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

/// Rendering failures.
#[derive(Debug, Error)]
pub enum RenderError {
    /// Two inputs that must have the same length do not.
    #[error("cannot render: {what} has {got} values, expected {want}")]
    LengthMismatch {
        /// What has the wrong length.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it must have.
        want: usize,
    },
    /// A layer index outside the grid.
    #[error("cannot render: layer {k} does not exist (the grid has {nz} layers)")]
    NoSuchLayer {
        /// The layer asked for.
        k: usize,
        /// Layers of the grid.
        nz: usize,
    },
    /// A NaN or infinite coordinate or value.
    #[error("cannot render: {0} has a non-finite value")]
    NonFinite(&'static str),
    /// A logarithmic axis over values ≤ 0.
    #[error("cannot render: a log axis needs values > 0")]
    LogAxisNotPositive,
    /// plotters failed.
    #[error("rendering failed")]
    Plot(#[source] DrawingAreaErrorKind<BitmapError>),
    /// PNG encoding failed.
    #[error("PNG encoding failed")]
    Png(#[source] png::EncodingError),
}

impl From<DrawingAreaErrorKind<BitmapError>> for RenderError {
    fn from(e: DrawingAreaErrorKind<BitmapError>) -> Self {
        RenderError::Plot(e)
    }
}

impl From<png::EncodingError> for RenderError {
    fn from(e: png::EncodingError) -> Self {
        RenderError::Png(e)
    }
}
