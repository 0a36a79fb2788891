"""The catalogue rigs' SSP 1.0 sources, one folder per rig (``<ID>/SystemStructure.ssd`` and
``<ID>/resources/*.ssv``, written from the maneuver catalogue by ``vehicle-rigs ssp-sources``), and
the shipped campaign files (``campaigns/*.toml``).

Installed as the data package ``vehicle_rigs.ssp``. ``vehicle-rigs build`` packs each rig with the
built FMUs into ``ssp/packed/<ID>.ssp`` of the working folder (not a source: git ignores it)."""
