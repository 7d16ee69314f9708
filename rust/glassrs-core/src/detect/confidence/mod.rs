//! Glass confidence maps (Jiang et al.): the (intensity, incidence, range) classifier
//! ([`mlp`]), the map built from it one scan at a time ([`map`]) and the classifier per point of
//! 16-line frames ([`points`]: the incidence of each beam from the frame itself; [`detector`]: the
//! `confmap` method).

pub mod detector;
pub mod map;
pub mod mlp;
pub mod points;

pub use map::{BeamHit, CellObservation, ConfidenceMap, Fusion, Params, Scan};
pub use mlp::Mlp;
