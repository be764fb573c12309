"""The viewer's edit wing: change the world from the browser.

Holds the :class:`~viewer.edit.editor.Editor` (a session's edit stack, the polygon being drawn,
the selection, autosave, an edit's rebuild), the edit handlers (:mod:`viewer.edit.handlers`:
clicks, drags and buttons turned into :mod:`planner.scene.edit` edits; :mod:`viewer.edit.files`:
Save as, download, upload, Random, reopen the last autosave), the upload inbox
(:mod:`viewer.edit.uploads`), ROS map bundles (:mod:`viewer.edit.map_files`, no viser), the Edit
tab (:mod:`viewer.edit.panel`) and its keys (:mod:`viewer.edit.keys`), and the edit nodes
(:mod:`viewer.edit.view`).

May import: ``planner`` (scene, formats, runs), :mod:`viewer.draw` (colours, primitives), and of
the viewer's own modules only those below the dispatch: the run handlers
(:mod:`viewer.handlers`), :mod:`viewer.requests` (the callback types). Never
:mod:`viewer.session`, :mod:`viewer.dispatch` or :mod:`viewer.worker` (``TYPE_CHECKING`` imports
for type hints only): the session composes the wing and the dispatch table lists its handlers.
"""
