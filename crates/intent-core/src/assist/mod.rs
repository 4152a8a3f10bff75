//! Haptic assistance laws and the intent arbiter (paper §4).
