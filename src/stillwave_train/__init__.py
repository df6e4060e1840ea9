"""Training and dataset tooling for stillwave's two networks; not part of the runtime package.

    python -m stillwave_train.segment.train --cache CACHE --minutes 50        # water segmentation
    python -m stillwave_train.reflect.dataset data/reflect                    # reflection pairs
    python -m stillwave_train.reflect.train --data data/reflect --run runs/reflect ...

``stillwave`` never imports this package: it reads the weights these scripts export
(src/stillwave/weights/*.safetensors and their JSON records).
"""
