"""What belongs to the paper (Darias, Sánchez, Gutiérrez, Paredes, *Simulation of grains
in a vibrated U-tube without interstitial fluid*) and to the neighbours it compares
with: their presets (``presets``: the figures' scenes, ``akiyama2001``,
``ohtsuki1998``, the demo, the paper's outer widths), and the figure plans with their
comparisons against the paper's numbers (``figures``: ``utube figure N``).

Layer: the top of the library, beside the command line: it may import every general
layer (facade, ``utube.io``, ``utube.analysis``, ``utube.sweeps``); none of them
imports it. Its presets reach the general catalogue (``utube.catalogue``) through the
``utube.presets`` entry point (docs/architecture.md): a new container of another
paper is a new module here, registered the same way.
"""
