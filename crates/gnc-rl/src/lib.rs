//! # gnc-rl — reinforcement learning: the Env trait, linear-FA Q-learning, DDPG (next issues).
#![deny(missing_docs)]
