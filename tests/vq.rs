//! Tests of the vq module (filled in by its issue).
