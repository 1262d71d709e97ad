//! # glide-policy-runtime
//!
//! Loads exported GLIDE actor weights from bytes and runs them without
//! allocation, on the host (the trainer's rollouts) and on board (Cortex-M).
#![cfg_attr(not(test), no_std)]
