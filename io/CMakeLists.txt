# dsm_io: the DTEX format (writer, reader, tile cache, lookups). Depends on core only.
