"""Outputs: files other tools open (:mod:`.io`: GeoTIFF, GeoJSON, CSV, folders written whole or not at all),
figures (:mod:`.plots`) and the HTML report (:mod:`.report`)."""
