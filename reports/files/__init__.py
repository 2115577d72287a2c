"""Files written whole: atomic writes, output-folder locks, safe names; CTG map exports."""
