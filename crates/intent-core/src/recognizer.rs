//! The online recogniser: one velocity sample in, an intent decision out.
