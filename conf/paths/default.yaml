root: .
raw: data/raw
processed: data/processed
outputs: outputs
shared: ../shared  # the read-only shared folder (recordings); relative paths are from root
