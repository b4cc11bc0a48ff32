"""Lightning training of the five networks on the stored field tensors (stage ``train``)."""
