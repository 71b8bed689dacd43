"""Looking at runs: the rerun recording, the cell's rerun entities, and opening a viewer."""
