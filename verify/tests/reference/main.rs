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
mod unit_case_document;
mod unit_case_text;
mod unit_checks_consistency;
mod unit_checks_flat;
mod unit_checks_floors;
mod unit_checks_jacobians;
mod unit_checks_nonzeros;
mod unit_checks_suite;
mod unit_flat;
mod unit_gains;
mod unit_tracking;
mod unit_trajectory;
mod unit_waypoints;
