pub mod c3d;
pub mod imu;
pub mod recognition;
