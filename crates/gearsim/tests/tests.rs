//! Integration tests of `gearsim` (one test binary, modules per area).
mod gear;
mod torque_files;
mod wind;
