"""Castigliano compliance model and OpenSees finite-element model of the SST manipulator; stiffness and deflection-compensator nodes."""
