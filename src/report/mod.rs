//! Everything written for people: the one trial's report ([`trial`]), merging shard summaries
//! ([`merge`]), regression checks ([`check`]), plots ([`plot`]), reading summaries back
//! ([`read`]), the reproduction report's numbers and figures ([`reproduce`]; its prose is the
//! binary's) and crash-safe file writing ([`io`]).

pub mod check;
pub mod io;
pub mod merge;
pub mod plot;
pub mod read;
pub mod reproduce;
pub mod trial;
