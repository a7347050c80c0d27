//! Particle beliefs and particle filters.
