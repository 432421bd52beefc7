//! Optimal control: problem definition, Legendre–Gauss–Lobatto pseudospectral transcription,
//! and the sparse SQP solver.
