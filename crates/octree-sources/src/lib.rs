//! # octree-sources
//!
//! Data-driven [`Solid`](octree_core::Solid)s for the octree builder: the
//! importers that turn real data files into something
//! [`octree_core::build()`] can classify.
//!
//! - [`field`]: isosurfaces of a regular 3D grid of samples (trilinear
//!   interpolation, a land/missing mask, a clip box), classified from a
//!   min/max pyramid;
//! - [`levitus`]: the Levitus (1982) ocean climatology from netCDF-3
//!   (temperature, salinity, and sound speed by Mackenzie 1981);
//! - [`blobs`]: the analytic blobs field of the peer benchmark;
//! - [`dicom`]: DICOM series folders and enhanced multi-frame files;
//! - [`nifti`]: NIfTI-1 (`.nii`, `.nii.gz`) and raw volumes; [`phantom`]: a
//!   synthetic CT phantom in Hounsfield units;
//! - [`pdb`]: molecules from PDB `ATOM`/`HETATM` records as unions of van der
//!   Waals spheres ([`spheres`]);
//! - [`city`]: a 16-bit heightmap with a colour texture plus GeoJSON building
//!   footprints extruded from it, each at its own depth;
//! - [`las`]: LiDAR point clouds (LAS, LAZ) as occupied voxels;
//! - [`vox`]: MagicaVoxel `.vox` models, one voxel one leaf, palette colours;
//! - [`recipes`]: how the fixture files made by our own code are written.
//!
//! Every importer checks its input once, at load, and reports a typed
//! [`Error`] that names the file and what is wrong; after that a solid's
//! `classify` and `surface` cannot fail.
//!
//! What this crate must never do: depend on an Octant crate other than
//! `octree-core`; trace rays, shade or know about pixels; spawn threads; fetch
//! anything over a network; answer `Inside` or `Outside` for a box it is not
//! sure of (classification is conservative and monotone, see
//! [`octree_core::Solid`]); panic on bad input files.

#![forbid(unsafe_code)]
// Per-axis loops `for a in 0..3` index several arrays (min, max, centre) in step.
#![allow(clippy::needless_range_loop)]

pub mod blobs;
pub mod city;
pub mod dicom;
pub mod error;
pub mod field;
pub mod las;
pub mod levitus;
pub mod netcdf_header;

pub mod nifti;
pub mod pdb;
pub mod phantom;
pub mod recipes;

pub mod spheres;
#[cfg(test)]
mod testing;
pub mod vox;

pub use error::{Error, ErrorKind};
