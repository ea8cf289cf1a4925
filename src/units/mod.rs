//! Physical units and dimensions for `vib`.
//!
//! Every quantity in a `.vib` file carries a unit and dimensions are checked
//! everywhere. Angles are tracked in two kinds, radians and cycles
//! (1 cycle = 2 pi rad), which convert exactly when values are added,
//! compared or bound to a slot (see [`Quantity::bind`]).

pub mod dimension;
pub mod format;
pub mod quantity;
pub mod ratio;
pub mod table;

pub use dimension::Dim;
pub use format::{format_quantity, format_sig, unit_string};
pub use quantity::Quantity;
pub use ratio::Ratio;
pub use table::{is_unit, parse_unit, unit_names, UnitError};
