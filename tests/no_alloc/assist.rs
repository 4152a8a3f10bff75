//! Allocation-free checks of the assist module.
