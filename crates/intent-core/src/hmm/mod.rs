//! Multi-stream discrete hidden Markov models (paper §3.2).
