//! ringside-policy: the Ready-to-React networks (VQ-VAE, condition transformer, diffusion head, online
//! decoder), DDIM, training, checkpoints and the per-fighter history buffer. Not implemented yet (issue
//! "The reaction policy"); this crate exports nothing until it is.
