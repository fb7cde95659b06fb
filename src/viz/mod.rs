//! Views of a session for people: the Foxglove 3-D scene and frame transforms.

pub mod scene;
