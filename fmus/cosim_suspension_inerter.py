"""Three-axis suspension element (any k/c/b network, acceleration inputs): see cosim_kernel.suspension."""
from cosim_kernel.suspension import SuspensionSlave


class CosimSuspensionInerter(SuspensionSlave):
    author = "cosim"
    description = "Three-axis suspension element, a network per axis x, y, z (any k/c/b network, acceleration inputs)"
    ACCELERATION = True

    def __init__(self, **kwargs):
        # the script must define a function of its own: with none, pythonfmu 0.7.0 loses the
        # script's namespace after the first instance (the next fails: "module has no attribute")
        super().__init__(**kwargs)
