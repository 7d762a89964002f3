//! Helpers shared by the parser tests (and the parse benchmark example).

pub mod printed_floats;
