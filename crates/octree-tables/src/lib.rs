//! # octree-tables
//!
//! Lookup tables generated at build time for the integer traversal: the
//! child-order table (256 state bytes x 8 sign octants) and the candidate-byte
//! tables of the state-byte computation.
//!
//! What this crate must never do: hold anything but generated tables and thin
//! accessors; depend on any other crate.
#![forbid(unsafe_code)]
