"""timbertwin: robotic assembly of timber structures by learning from demonstration.

After Kramberger et al., "Robotic Assembly of Timber Structures in a Human-Robot
Collaboration Setup", Front. Robot. AI 8:768038 (2022).
"""

from timbertwin.errors import TimbertwinError

__version__ = "0.1.0"

__all__ = ["TimbertwinError", "__version__"]
