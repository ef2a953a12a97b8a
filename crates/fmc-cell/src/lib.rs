//! Cells: a robot, its tool, force/torque sensor and arm, at a rate, with safety limits,
//! on any backend (simulated plants, simulated devices over the wire, hardware), built
//! from a cell file; the one place where a sensor, a pipeline, a controller, a resolver, a
//! supervisor and an arm are wired together.
#![warn(missing_docs)]
