//! Tests of the assist module (filled in by its issue).
