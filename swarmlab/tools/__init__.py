"""Tools over saved runs and genomes: evaluate, animate, viewer, report, plots."""
