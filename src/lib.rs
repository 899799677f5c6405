//! opq: planning with probabilistic opacity and transparency.
//!
//! Programs use [`api`]: load a scenario, compile it, read the values, the policy and
//! the pictures; the modules below are the stages it is built on.
//!
//! The stages, in the order data flows through them: [`syntax`] → [`check`] →
//! [`model`] → [`ltlf`] → [`automata`] (used by [`ltlf`] and [`opacity`]) →
//! [`opacity`] → [`product`] → [`lp`] → [`policy`]. [`pipeline`] drives them;
//! [`cli`], [`report`], [`export`], [`import`] (over [`input`]), [`formatter`], [`lsp`]
//! and [`sim`] sit on top. Each stage has its own data type and one entry function. Shared by the
//! stages: [`sparse`] (sparse LU and Markov-chain solves), [`limit`], [`output`],
//! [`rng`], [`hash`], [`parallel`], [`wrap`], [`control`] (progress and cancellation) and
//! [`diag`].

pub mod api;
pub mod automata;
pub mod check;
pub mod cli;
pub mod control;
pub mod design;
pub mod diag;
pub mod export;
pub mod formatter;
pub mod hash;
pub mod import;
pub mod input;
pub mod limit;
pub mod lp;
pub mod lsp;
pub mod ltlf;
pub mod model;
pub mod opacity;
pub mod output;
pub mod parallel;
pub mod pipeline;
pub mod policy;
pub mod product;
pub mod progress;
pub mod report;
pub mod rng;
pub mod sim;
pub mod sparse;
pub mod syntax;
pub mod wrap;
