"""Shape libraries: the SQLite index (store, no bpy) and reading libraries on disk (indexer, bpy)."""
