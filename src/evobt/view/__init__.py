"""``evobt view``: run folders, trees and episodes as pages in a browser.

:mod:`~evobt.view.folders` finds and reads run and experiment folders (read only, never
taking a run's lock), :mod:`~evobt.view.pages` turns what they hold, and traced episodes,
into the JSON the page shows, :mod:`~evobt.view.server` serves it on loopback and
:mod:`~evobt.view.report` writes the same pages as one file that works offline.
"""
