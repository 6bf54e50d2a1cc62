"""Physics kernel shared by the cosim FMUs (bundled into each FMU at build time)."""
