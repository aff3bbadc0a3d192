//! Exact brute-force reference traversal for tests.
