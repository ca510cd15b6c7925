//! Motion recognition from force plates (report 3.1.1, 4.1.2–4.1.4): a database of preprocessed repetitions,
//! the preprocessing shared by the database and the queries, the ε-criterion of Algorithm 1 and its elastic
//! variant, recognition and its evaluation.

pub mod build;
pub mod database;
/// The elastic criterion lives with the kernels (`crate::compute::elastic`); its old path still works.
pub use crate::compute::elastic;
pub mod evaluate;
pub mod identify;
pub mod preprocess;
pub mod recognize;
pub mod tune;

pub use recognize::{Matching, MotionScore, Query, Recognition, RecognizeOptions, recognize};
