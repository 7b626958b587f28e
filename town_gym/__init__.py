"""town-gym: CARLA Town03-06-like driving environments for zero-shot cross-town transfer."""
