"""The components a circuit is made of: chambers (bellow, tank), pipes and their four models,
the other connectors, and the monolithic airspring models."""
