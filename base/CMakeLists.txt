# What every library uses: one-line error text and the atomic file replace. Below all others.
raygate_library(raygate_base)
