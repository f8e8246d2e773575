//! cross-checks
