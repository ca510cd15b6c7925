pub mod imu;
pub mod recognition;
