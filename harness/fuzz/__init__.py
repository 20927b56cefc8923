"""Generated buildings and missions (hypothesis), flown in lockstep, failures shrunk and kept."""
