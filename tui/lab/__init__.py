"""The lab: what an experiment is and does, without a screen.

Settings, agent specs and configs, scenario files and presets, the simulation the app
shows (lanes, lockstep, episode history), lab files, map editing, exports and series
helpers. Nothing here imports textual: ``tabrl-tui train`` and tests use it bare.
"""
