//! The benchmarks built on the earlier stages: the learning benchmark (paper Tables 1 and 2 and
//! the error-vs-unevenness figure).

pub mod learning;
