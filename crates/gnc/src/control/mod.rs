//! Control laws: PID, LQR, linear MPC, real-time NMPC driver.
