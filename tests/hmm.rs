//! Tests of the hmm module (filled in by its issue).
