//! Glass confidence maps (Jiang et al.): the (intensity, incidence, range) classifier
//! ([`mlp`]) and the map built from it one scan at a time ([`map`]).

pub mod map;
pub mod mlp;

pub use map::{BeamHit, CellObservation, ConfidenceMap, Fusion, Params, Scan};
pub use mlp::Mlp;
