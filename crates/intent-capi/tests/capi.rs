//! Tests of the C ABI: through the entry points from Rust (bad input, the
//! servo step against the simulator), the committed header against
//! cbindgen, and the C and C++ examples compiled and run against the
//! static library.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

#[path = "capi/arrays.rs"]
mod arrays;
#[path = "capi/c.rs"]
mod c;
mod common;
#[path = "capi/errors.rs"]
mod errors;
#[path = "capi/goals.rs"]
mod goals;
#[path = "capi/header.rs"]
mod header;
#[path = "capi/safety.rs"]
mod safety;
#[path = "capi/sim.rs"]
mod sim;
