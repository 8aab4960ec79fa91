"""Whether and how fast learning converges: the trial-to-trial map (`ilc-fmi analyze`) and the criteria
that judge a run's trials."""
