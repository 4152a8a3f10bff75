//! Tests of the psd module (filled in by its issue).
