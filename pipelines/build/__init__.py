"""Dataset builds: the generic executor (`executor`: shard plan, local process pool or Ray,
resume; `markers`, `stats`), the two builds (`loco3dfront`, `sampaug`), `make datasets`
(`datasets`) and what a data engineer sees after a build (`summary`)."""
