//! # gnc-rocket — vertical rocket barge landing on rapier2d
#![deny(missing_docs)]
