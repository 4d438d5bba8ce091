"""acoustic: AE hits, events, event rates and energies with obspy."""
