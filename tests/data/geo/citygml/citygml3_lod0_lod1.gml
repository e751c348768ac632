<?xml version="1.0" encoding="UTF-8"?>
<!-- CityGML 3.0 LoD0/LoD1 buildings written for umbra's tests (see SOURCE.txt). -->
<core:CityModel xmlns:core="http://www.opengis.net/citygml/3.0" xmlns:bldg="http://www.opengis.net/citygml/building/3.0" xmlns:con="http://www.opengis.net/citygml/construction/3.0" xmlns:gml="http://www.opengis.net/gml/3.2">
  <core:cityObjectMember>
    <bldg:Building gml:id="C1">
      <con:height><con:Height><con:highReference>highestRoofEdge</con:highReference><con:lowReference>lowestGroundPoint</con:lowReference><con:status>measured</con:status><con:value uom="m">9</con:value></con:Height></con:height>
      <core:lod0MultiSurface><gml:MultiSurface srsName="EPSG:25832" srsDimension="3"><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500010 5400010 100 500030 5400010 100 500030 5400025 100 500010 5400025 100 500010 5400010 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface></core:lod0MultiSurface>
    </bldg:Building>
  </core:cityObjectMember>
  <core:cityObjectMember>
    <bldg:Building gml:id="C2">
      <core:lod1Solid><gml:Solid srsName="EPSG:25832" srsDimension="3"><gml:exterior><gml:CompositeSurface><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500050 5400050 100 500050 5400060 100 500070 5400060 100 500070 5400050 100 500050 5400050 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500050 5400050 107 500070 5400050 107 500070 5400060 107 500050 5400060 107 500050 5400050 107</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500050 5400050 100 500070 5400050 100 500070 5400050 107 500050 5400050 107 500050 5400050 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500070 5400050 100 500070 5400060 100 500070 5400060 107 500070 5400050 107 500070 5400050 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500070 5400060 100 500050 5400060 100 500050 5400060 107 500070 5400060 107 500070 5400060 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>500050 5400060 100 500050 5400050 100 500050 5400050 107 500050 5400060 107 500050 5400060 100</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:CompositeSurface></gml:exterior></gml:Solid></core:lod1Solid>
    </bldg:Building>
  </core:cityObjectMember>
</core:CityModel>
