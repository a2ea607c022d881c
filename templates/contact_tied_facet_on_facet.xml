		<contact name="$name" type="tied-facet-on-facet" surface_pair="$surface_pair">
			<laugon>$laugon</laugon>
			<tolerance$tolerance_lc>$tolerance</tolerance>
			<penalty>$penalty</penalty>
			<minaug>$minaug</minaug>
			<maxaug>$maxaug</maxaug>
			<search_tolerance>$search_tolerance</search_tolerance>
			<gap_offset>0</gap_offset>
		</contact>
