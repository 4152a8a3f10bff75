//! Allocation-free checks of the hmm module.
