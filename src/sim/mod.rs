//! The synthetic laboratory: subjects with known inertial parameters, motion series modelled on the report's
//! exercises, two force plates, motion capture and IMUs, all generated from one seed with ground truth
//! (report 4.1.1, 4.2.1, 4.3.1). It is dynid's demo data and the bench on which recognition, identification
//! and IMU kinematics are measured.

pub mod grade;
pub mod imu;
pub mod imu_eval;
pub mod lab;
pub mod motion;
pub mod osim_lab;
pub mod plates;
pub mod rng;
pub mod score;
pub mod subject;
pub mod suit;

pub use rng::SimRng;
