"""Data shipped with the vision package: the default colour table (`colortable.npy`)."""
