//! ringside-py: the PyO3 module `ringside` (Gymnasium, PettingZoo, vector env). Not implemented yet (issue
//! "The environment"); this crate exports nothing until it is.
