"""Files on disk: images, rigs, scenes; all writes are atomic."""
