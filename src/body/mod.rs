pub mod joint_centres;
pub mod marker_model;
