"""weldmap: photos in, seam map and scan path out. Robot- and simulator-agnostic."""
