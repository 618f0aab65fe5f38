//! ringside-physics: the capsule body model, the Rapier contact world, contacts, penetration, hits,
//! correction and the MuJoCo cross-check. Not implemented yet (issue "Physics coupling"); this crate
//! exports nothing until it is.
