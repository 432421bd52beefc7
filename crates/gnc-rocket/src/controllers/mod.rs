//! Landing controllers on the rocket environment. So far the thesis's own PID
//! ([`thesis_pid::ThesisPid`]), with its gains and quirks, to evaluate it as the thesis did;
//! the designed PID, LQR and MPC arrive with the landing-controller issue.

pub mod thesis_pid;
