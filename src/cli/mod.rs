pub mod c3d;
pub mod recognition;
