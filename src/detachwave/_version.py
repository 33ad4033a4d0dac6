"""The package's version, in a leaf module: submodules read it from here rather than from the
``detachwave`` package, whose ``__init__`` (the public facade) imports them."""
__version__ = "0.1.0"
