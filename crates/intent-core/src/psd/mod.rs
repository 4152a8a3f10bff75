//! PSD framing of a velocity stream (paper §3.1, eq. 3).
