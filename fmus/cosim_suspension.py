"""Three-axis suspension element (k/c networks, no acceleration feedthrough): see cosim_kernel.suspension."""
from cosim_kernel.suspension import SuspensionSlave


class CosimSuspension(SuspensionSlave):
    author = "cosim"
    description = "Three-axis suspension element, a network per axis x, y, z (k/c networks, no acceleration feedthrough)"
    ACCELERATION = False

    def __init__(self, **kwargs):
        # the script must define a function of its own: with none, pythonfmu 0.7.0 loses the
        # script's namespace after the first instance (the next fails: "module has no attribute")
        super().__init__(**kwargs)
