//! Motor identification for commissioning.

pub(crate) mod regressor;
