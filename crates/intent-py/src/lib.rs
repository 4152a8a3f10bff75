//! Python bindings for `intent` (not built yet: see the README's status table).
