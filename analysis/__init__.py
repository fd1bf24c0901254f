"""Reads run folders: loaders, figures. Knows the files, not the engines' internals."""
