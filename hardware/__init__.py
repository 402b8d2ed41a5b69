"""Hardware drivers (compass, sensor board, Andros link) behind one interface, and the simulator."""
