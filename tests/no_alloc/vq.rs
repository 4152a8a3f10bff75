//! Allocation-free checks of the vq module.
