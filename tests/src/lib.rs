//! Cross-check helpers shared by the integration tests.
