//! Float parametric traversal (Revelles et al. 2000 style), the classic baseline.
