"""Looking at runs: the rerun recording, the cell's rerun entities, and opening a viewer."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "recording": ["write_recording"],
    "viewing": ["open_recording"],
})
