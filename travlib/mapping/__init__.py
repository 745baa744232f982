"""Dense oriented traversability maps over heightmaps (paper, Sec. IV-B, IV-C)."""
