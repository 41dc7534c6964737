"""Cyclone DDS side of the simulator: topic types matching protocol/dds/hapticsim_topics.idl, and readers."""
