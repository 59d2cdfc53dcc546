"""Tools beside the product: fitting the flight software's functionalizations to the truth
(``fsw_fit``), certificates and zenoh files for a remote flight computer (``security``)."""
