//! Allocation-free checks of the psd module.
