"""Authoring tools that write scene folders: parts, tables, textures. Scenes are data once written."""
