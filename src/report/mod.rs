//! Everything written for people: the one trial's report ([`trial`]), merging shard summaries
//! ([`merge`]), regression checks ([`check`]), plots ([`plot`]), the reproduction report
//! ([`reproduce`]) and crash-safe file writing ([`io`]).

pub mod check;
pub mod io;
pub mod merge;
pub mod plot;
pub mod reproduce;
pub mod trial;
