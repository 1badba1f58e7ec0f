"""The scenes: scripts run as `mpirun -n N python problems/<scene>.py` or `gsh-fem run <scene>`."""
