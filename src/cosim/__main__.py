from cosim.cli import entry

entry()
