"""Photographing the part: the capture's configuration, the views, the session that moves the arm and renders, the joint log, previews and training datasets."""
