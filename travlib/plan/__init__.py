"""Planning on probabilistic traversability maps (paper, Sec. IV-E)."""
