//! ringside-env: the bout loop coupling policy and physics, reset/step, observations, rewards, the scripted
//! boxer and the sparring generator. Not implemented yet (issues "Synthetic sparring" and "The environment");
//! this crate exports nothing until it is.
