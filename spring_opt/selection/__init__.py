"""Motor and gearhead selection over a catalogue (catalogue.py reads it, select.py ranks and rates the
pairs). docs/select.md."""
