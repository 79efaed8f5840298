<?xml version="1.0" encoding="utf-8"?>
<ModelMetadata version="1">
	<!--Spatial Reference System-->
	<SRS>EPSG:32633</SRS>
	<!--Origin in Spatial Reference System-->
	<SRSOrigin>526520.000,5623010.000,0.000</SRSOrigin>
	<Texture>
		<ColorSource>Visible</ColorSource>
	</Texture>
</ModelMetadata>
