//! The `.oct` file format (placeholder until the storage work lands).
