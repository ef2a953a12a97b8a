//! Identification for fmc: measuring the testbed as the thesis's chapter 3 does, and the
//! arm's dynamic parameters beyond it (section 2.1.3). Every procedure runs on the
//! `fmc-devices` traits (a `JointModule`, an `Arm`, a `ForceTorqueSensor`), never on a
//! driver, so the same code identifies a simulated module on the virtual bus and a real
//! one over SocketCAN or socketcand. `docs/identification.md` describes each procedure,
//! its equations and the steps a user with the hardware takes.
#![warn(missing_docs)]
