pub mod batch;
pub mod c3d;
pub mod demo;
pub mod imu;
pub mod pipeline;
pub mod recognition;
