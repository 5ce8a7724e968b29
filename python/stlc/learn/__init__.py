"""AL-STL learning: demonstrations, reward inference, RL training and `stlc run`.

Imports torch and Stable-Baselines3 lazily (only the submodules that need them do), so
`import stlc.learn.episode` stays light."""
