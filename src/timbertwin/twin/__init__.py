"""The assembly digital twin: services, sequencer, evaluation, collaboration mode.

Submodules are imported explicitly (``timbertwin.twin.evaluation``, ...) so that this
package does not pull MuJoCo or SQLAlchemy in by itself.
"""
