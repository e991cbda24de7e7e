"""highD in, SUMO files out: the highD reader, the network builder and the scenario converter."""
