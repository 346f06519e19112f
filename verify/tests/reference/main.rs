//! The integration tests of `quadcable-verify`, linked as one test binary (one link of the
//! reference and its dependencies instead of one per file). Each module is one former test file;
//! `common` holds the helpers they share.

mod agreement;
mod case_json;
mod chart_numdiff;
mod common;
mod conservation;
mod gains;
mod module_graph;
mod special_cases;
